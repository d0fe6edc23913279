//! How the report prints a value with its spread, one rule for every table.

/// `mean ± std` as the report prints it: one decimal, or as a percentage with one
/// decimal for shares; the mean alone where there is no deviation. Empty for no mean.
pub fn with_spread(mean: Option<f64>, spread: Option<f64>, share: bool) -> String {
    let scale = if share { 100.0 } else { 1.0 };
    let unit = if share { "%" } else { "" };
    match (mean, spread) {
        (Some(m), Some(s)) => format!("{:.1}{unit} ± {:.1}", m * scale, s * scale),
        (Some(m), None) => format!("{:.1}{unit}", m * scale),
        (None, _) => String::new(),
    }
}

/// Energy per step with its spread, to three decimals (the dissertation prints two).
pub fn energy(mean: Option<f64>, spread: Option<f64>) -> String {
    match (mean, spread) {
        (Some(m), Some(s)) => format!("{m:.3} ± {s:.3}"),
        (Some(m), None) => format!("{m:.3}"),
        (None, _) => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_are_printed_with_one_decimal_and_shares_as_percentages() {
        assert_eq!(with_spread(Some(-123.456), Some(2.04), false), "-123.5 ± 2.0");
        assert_eq!(with_spread(Some(0.5213), Some(0.004), true), "52.1% ± 0.4");
        assert_eq!(with_spread(Some(1.0), None, true), "100.0%");
        assert_eq!(with_spread(None, Some(1.0), false), "");
        assert_eq!(
            (energy(Some(0.3571), Some(0.0168)), energy(Some(0.33), None)),
            ("0.357 ± 0.017".into(), "0.330".into())
        );
    }
}
