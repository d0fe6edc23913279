//! The dissertation's published numbers (its tables and figures, read as docs/choices.md says), to set beside ours.

/// What the dissertation reports for the final agent of `env` on `scenario`, in its
/// own words and units: MountainCar as "MCV1 score, success"; temperature as "control /
/// preheating (heater/cooler/window, energy per step)".
pub fn published(env: &str, scenario: &str) -> Option<&'static str> {
    Some(match (env, scenario) {
        ("mountaincar-v1", "standard") => "−123, 100%",
        ("mountaincar-v2", "standard") => "−106, 100%",
        ("mountaincar-v1", "force-0.01") => "−43",
        ("mountaincar-v2", "force-0.01") => "−34",
        ("mountaincar-v1", "force-0.05") => "−41, 100%",
        ("mountaincar-v2", "force-0.05") => "fails",
        ("mountaincar-v1" | "mountaincar-v2", "force-0.1" | "mirrored" | "extended") => "fails",
        ("mountaincar-v1", "steep") => "−139, 95.5%",
        ("mountaincar-v2", "steep") => "−142, 100%",
        ("tempreg-v4.0", "standard") => "53% / 68% (33/33/48%, 0.33)",
        ("tempreg-v4.1", "standard") => "58% / 52% (34/34/65%, 0.34)",
        ("tempreg-v4.2", "standard") => "63% / 3%",
        ("tempreg-v4.0", "switch-12") => "15% / 53% (energy 0.41)",
        ("tempreg-v4.1", "switch-12") => "26% / 43% (energy 0.37)",
        ("tempreg-v4.0", "switch-144") => "26% / 75% (energy 0.57)",
        ("tempreg-v4.1", "switch-144") => "24% / 50% (energy 0.56)",
        ("tempreg-v4.0", "hot") => "33% / 53% (30/26/60%)",
        ("tempreg-v4.1", "hot") => "20% / 20% (29/37/76%)",
        ("tempreg-v4.0", "small-changes") => "61% / 72% (energy 0.27)",
        ("tempreg-v4.1", "small-changes") => "72% / 67% (energy 0.26)",
        ("tempreg-v4.0", "fast-small") => "32% / 51% (20/29/41%, 0.25)",
        ("tempreg-v4.1", "fast-small") => "59% / 66% (22/18/42%, 0.21)",
        _ => return None,
    })
}

/// Whether a sweep configuration's label (`key=value`) is the value the dissertation
/// chose for the env family (`mountaincar` or `tempreg`; Tables 3.1 and 4.2).
pub fn chosen(family: &str, label: &str) -> bool {
    let finals: &[&str] = match family {
        "mountaincar" => &[
            "loss=mse",
            "learning_rate=0.0005",
            "eps_min=0.05",
            "eps_decay_steps=50000",
            "memory_size=100000",
            "batch_size=512",
            "target_update=1000",
        ],
        "tempreg" => &[
            "loss=mse",
            "learning_rate=0.00025",
            "eps_min=0.001",
            "eps_decay_steps=28800",
            "memory_size=57600",
            "batch_size=256",
            "target_update=14400",
        ],
        _ => &[],
    };
    finals.contains(&label)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_scenario_of_the_final_agents_has_its_published_value() {
        for scenario in ["standard", "force-0.01", "force-0.05", "force-0.1", "steep", "mirrored", "extended"]
        {
            for env in ["mountaincar-v1", "mountaincar-v2"] {
                assert!(published(env, scenario).is_some(), "{env} {scenario}");
            }
        }
        for scenario in ["standard", "switch-12", "switch-144", "hot", "small-changes", "fast-small"] {
            for env in ["tempreg-v4.0", "tempreg-v4.1"] {
                assert!(published(env, scenario).is_some(), "{env} {scenario}");
            }
        }
        assert_eq!(published("tempreg-v4.2", "hot"), None, "V4.2 was tested on the standard scenario only");
        assert!(chosen("mountaincar", "batch_size=512") && !chosen("tempreg", "batch_size=512"));
    }
}
