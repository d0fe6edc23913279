//! The dissertation's published numbers (its tables and figures, read as docs/choices.md says), to set beside ours.

/// Where in our experiments a published number is read.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum At {
    /// The final agents' greedy test on a scenario (1000 episodes).
    Test(&'static str),
    /// The validation curve at a training episode.
    Episode(u32),
    /// The validation curve's highest point.
    Peak,
    /// The validation curve's last point.
    End,
    /// A reference policy's test on a scenario (the reading's label names the policy).
    Reference(&'static str),
}

/// Which way a metric improves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Better {
    /// Higher is better (returns, success, control, preheating).
    Higher,
    /// Lower is better (energy).
    Lower,
    /// A description of behaviour (component use): only the same or different.
    Neither,
}

/// One number the dissertation publishes, with where ours is read.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reading {
    /// The experiment (`experiments/NAME.toml`) and configuration it is compared with.
    pub experiment: &'static str,
    /// The configuration's label.
    pub label: &'static str,
    /// Its env id.
    pub env: &'static str,
    /// Where in that configuration's results.
    pub at: At,
    /// The metric, as the CSV columns name it (`mean_reward`, `control_score`, ...).
    pub metric: &'static str,
    /// The published value, shares as fractions.
    pub value: f64,
    /// How far off still counts as the same: the rounding of the printed number, the
    /// dissertation's own "±2%" on its temperature shares, or 10 for a value read off a
    /// figure in words ("near −100", docs/choices.md).
    pub margin: f64,
    /// Which way is better.
    pub better: Better,
    /// Where the dissertation says it.
    pub source: &'static str,
}

const SCORE: f64 = 0.5;
const SHARE: f64 = 0.02;
const ENERGY: f64 = 0.005;
const FIGURE: f64 = 10.0;
/// A share the seed estimates in words ("roughly 35%", "around 83%").
const ESTIMATE: f64 = 0.05;

const fn test(
    label: &'static str,
    env: &'static str,
    scenario: &'static str,
    metric: &'static str,
    value: f64,
) -> Reading {
    let (margin, better) = match metric.as_bytes() {
        b"mean_reward" => (SCORE, Better::Higher),
        b"success_rate" => (0.01, Better::Higher),
        b"energy_per_step" => (ENERGY, Better::Lower),
        b"heater" | b"cooler" | b"window" => (SHARE, Better::Neither),
        _ => (SHARE, Better::Higher),
    };
    let (experiment, source) = match env.as_bytes()[0] {
        b'm' => ("final-mountaincar", "section 3.4"),
        _ => ("final-tempreg", "section 4.5"),
    };
    Reading { experiment, label, env, at: At::Test(scenario), metric, value, margin, better, source }
}

const fn curve(
    experiment: &'static str,
    label: &'static str,
    env: &'static str,
    at: At,
    value: f64,
    source: &'static str,
) -> Reading {
    Reading {
        experiment,
        label,
        env,
        at,
        metric: "mean_reward",
        value,
        margin: FIGURE,
        better: Better::Higher,
        source,
    }
}

const MC1: &str = "mountaincar-v1";
const MC2: &str = "mountaincar-v2";
const T40: &str = "tempreg-v4.0";
const T41: &str = "tempreg-v4.1";
const T42: &str = "tempreg-v4.2";

/// Every number the dissertation publishes about its agents, as SPEC.md lists the test
/// results and the seed's text states its figures' readings.
pub const READINGS: [Reading; 77] = [
    test("mcv1", MC1, "standard", "mean_reward", -123.0),
    test("mcv1", MC1, "standard", "success_rate", 1.0),
    test("mcv2", MC2, "standard", "mean_reward", -106.0),
    test("mcv2", MC2, "standard", "success_rate", 1.0),
    test("mcv1", MC1, "force-0.01", "mean_reward", -43.0),
    test("mcv1", MC1, "force-0.01", "success_rate", 1.0),
    test("mcv2", MC2, "force-0.01", "mean_reward", -34.0),
    test("mcv2", MC2, "force-0.01", "success_rate", 1.0),
    test("mcv1", MC1, "force-0.05", "mean_reward", -41.0),
    test("mcv1", MC1, "force-0.05", "success_rate", 1.0),
    test("mcv2", MC2, "force-0.05", "success_rate", 0.0),
    test("mcv1", MC1, "force-0.1", "success_rate", 0.0),
    test("mcv2", MC2, "force-0.1", "success_rate", 0.0),
    test("mcv1", MC1, "steep", "mean_reward", -139.0),
    Reading { margin: 0.005, ..test("mcv1", MC1, "steep", "success_rate", 0.955) },
    test("mcv2", MC2, "steep", "mean_reward", -142.0),
    test("mcv2", MC2, "steep", "success_rate", 1.0),
    test("mcv1", MC1, "mirrored", "success_rate", 0.0),
    test("mcv2", MC2, "mirrored", "success_rate", 0.0),
    test("mcv1", MC1, "extended", "success_rate", 0.0),
    test("mcv2", MC2, "extended", "success_rate", 0.0),
    test("v4.0", T40, "standard", "control_score", 0.53),
    test("v4.0", T40, "standard", "preheat_score", 0.68),
    test("v4.0", T40, "standard", "heater", 0.33),
    test("v4.0", T40, "standard", "cooler", 0.33),
    test("v4.0", T40, "standard", "window", 0.48),
    test("v4.0", T40, "standard", "energy_per_step", 0.33),
    test("v4.1", T41, "standard", "control_score", 0.58),
    test("v4.1", T41, "standard", "preheat_score", 0.52),
    test("v4.1", T41, "standard", "heater", 0.34),
    test("v4.1", T41, "standard", "cooler", 0.34),
    test("v4.1", T41, "standard", "window", 0.65),
    test("v4.1", T41, "standard", "energy_per_step", 0.34),
    test("v4.2", T42, "standard", "control_score", 0.63),
    test("v4.2", T42, "standard", "preheat_score", 0.03),
    // "Changing the preheating range to ± 1 results in both agents scoring around 90%".
    test("v4.0", T40, "standard", "preheat_score_1deg", 0.90),
    test("v4.1", T41, "standard", "preheat_score_1deg", 0.90),
    test("v4.0", T40, "switch-12", "control_score", 0.15),
    test("v4.0", T40, "switch-12", "preheat_score", 0.53),
    test("v4.0", T40, "switch-12", "energy_per_step", 0.41),
    test("v4.1", T41, "switch-12", "control_score", 0.26),
    test("v4.1", T41, "switch-12", "preheat_score", 0.43),
    test("v4.1", T41, "switch-12", "energy_per_step", 0.37),
    test("v4.0", T40, "switch-144", "control_score", 0.26),
    test("v4.0", T40, "switch-144", "preheat_score", 0.75),
    test("v4.0", T40, "switch-144", "energy_per_step", 0.57),
    test("v4.1", T41, "switch-144", "control_score", 0.24),
    test("v4.1", T41, "switch-144", "preheat_score", 0.50),
    test("v4.1", T41, "switch-144", "energy_per_step", 0.56),
    test("v4.0", T40, "hot", "control_score", 0.33),
    test("v4.0", T40, "hot", "preheat_score", 0.53),
    test("v4.0", T40, "hot", "heater", 0.30),
    test("v4.0", T40, "hot", "cooler", 0.26),
    test("v4.0", T40, "hot", "window", 0.60),
    test("v4.1", T41, "hot", "control_score", 0.20),
    test("v4.1", T41, "hot", "preheat_score", 0.20),
    test("v4.1", T41, "hot", "heater", 0.29),
    test("v4.1", T41, "hot", "cooler", 0.37),
    test("v4.1", T41, "hot", "window", 0.76),
    test("v4.0", T40, "small-changes", "control_score", 0.61),
    test("v4.0", T40, "small-changes", "preheat_score", 0.72),
    test("v4.0", T40, "small-changes", "energy_per_step", 0.27),
    test("v4.1", T41, "small-changes", "control_score", 0.72),
    test("v4.1", T41, "small-changes", "preheat_score", 0.67),
    test("v4.1", T41, "small-changes", "energy_per_step", 0.26),
    test("v4.0", T40, "fast-small", "control_score", 0.32),
    test("v4.0", T40, "fast-small", "preheat_score", 0.51),
    test("v4.0", T40, "fast-small", "heater", 0.20),
    test("v4.0", T40, "fast-small", "cooler", 0.29),
    test("v4.0", T40, "fast-small", "window", 0.41),
    test("v4.0", T40, "fast-small", "energy_per_step", 0.25),
    test("v4.1", T41, "fast-small", "control_score", 0.59),
    test("v4.1", T41, "fast-small", "preheat_score", 0.66),
    test("v4.1", T41, "fast-small", "heater", 0.22),
    test("v4.1", T41, "fast-small", "cooler", 0.18),
    test("v4.1", T41, "fast-small", "window", 0.42),
    test("v4.1", T41, "fast-small", "energy_per_step", 0.21),
];

/// The figures' readings the seed states in words (sections 3.3 and 4.4).
pub const FIGURE_READINGS: [Reading; 10] = [
    // "DQN consistently reaches -140 average total reward by episode 400".
    curve("algorithms-mountaincar", "dqn", MC1, At::Episode(400), -140.0, "section 3.3, Figure 3.1"),
    // "as 512 consistently reaches a peak of over -120 total reward".
    curve("sweeps-mountaincar", "batch_size=512", MC1, At::Peak, -120.0, "section 3.3, Table 3.1"),
    // "the agent reaches near -100 total reward, but this behaviour is inconsistent".
    curve("final-mountaincar", "mcv1", MC1, At::Peak, -100.0, "section 3.3, Figure 3.2"),
    // "MCV2 learns the task immediately within the first 50 episodes … -150 average
    // reward 50 episodes in to -190 average reward 100 episodes in".
    curve("final-mountaincar", "mcv2", MC2, At::Episode(50), -150.0, "section 3.3, Figure 3.2"),
    curve("final-mountaincar", "mcv2", MC2, At::Episode(100), -190.0, "section 3.3, Figure 3.2"),
    // "DDQN consistently achieves the highest reward near -100, which is roughly 20
    // better than DQN and Duelling".
    curve("algorithms-tempreg", "ddqn", T41, At::End, -100.0, "section 4.4, Figure 4.1"),
    curve("algorithms-tempreg", "dqn", T41, At::End, -120.0, "section 4.4, Figure 4.1"),
    curve("algorithms-tempreg", "dueling", T41, At::End, -120.0, "section 4.4, Figure 4.1"),
    // "The best average reward is around -150" (PER).
    curve("algorithms-tempreg", "per", T41, At::Peak, -150.0, "section 4.4, Figure 4.1"),
    // "A value of 28800 can be selected as it reaches a consistent peak of -65 reward".
    curve("sweeps-tempreg", "target_update=28800", T41, At::Peak, -65.0, "section 4.4, Table 4.2"),
];

/// The best possible control scores the seed estimates (section 4.5), set beside the
/// thermostat's: the reference controller that brings the inside into the band as fast
/// as the heater and cooler can and holds it there (`actor::Thermostat`). A property of
/// the env, not of an agent, so only the same or different.
pub const REFERENCE_READINGS: [Reading; 3] = {
    const fn best_control(scenario: &'static str, value: f64) -> Reading {
        Reading {
            experiment: "final-tempreg",
            label: "thermostat",
            env: T41,
            at: At::Reference(scenario),
            metric: "control_score",
            value,
            margin: ESTIMATE,
            better: Better::Neither,
            source: "section 4.5",
        }
    }
    // "The best possible control scores for 12 and 144 steps are roughly 35% and 95%";
    // "Taking 4 steps on average to transition, it is possible to achieve a control score
    // of around 83%" (small-changes).
    [best_control("switch-12", 0.35), best_control("switch-144", 0.95), best_control("small-changes", 0.83)]
};

/// A parameter value the dissertation chose by a sweep, one at a time from the base
/// preset (Tables 3.1 and 4.2), to compare with the sweep's configurations of that key.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Choice {
    /// The sweep experiment.
    pub experiment: &'static str,
    /// Its env id.
    pub env: &'static str,
    /// The swept key as the configurations' labels name it (`learning_rate`).
    pub key: &'static str,
    /// The chosen value as the labels write it (`0.0005`).
    pub value: &'static str,
    /// Where the dissertation says it.
    pub source: &'static str,
}

const fn chose(experiment: &'static str, key: &'static str, value: &'static str) -> Choice {
    let (env, source) = match experiment.as_bytes()[7] {
        b'm' => (MC1, "section 3.3, Table 3.1"),
        _ => (T41, "section 4.4, Table 4.2"),
    };
    Choice { experiment, env, key, value, source }
}

/// The "Final" column of Tables 3.1 and 4.2.
pub const CHOICES: [Choice; 14] = [
    chose("sweeps-mountaincar", "loss", "mse"),
    chose("sweeps-mountaincar", "learning_rate", "0.0005"),
    chose("sweeps-mountaincar", "eps_min", "0.05"),
    chose("sweeps-mountaincar", "eps_decay_steps", "50000"),
    chose("sweeps-mountaincar", "memory_size", "100000"),
    chose("sweeps-mountaincar", "batch_size", "512"),
    chose("sweeps-mountaincar", "target_update", "1000"),
    chose("sweeps-tempreg", "loss", "mse"),
    chose("sweeps-tempreg", "learning_rate", "0.00025"),
    chose("sweeps-tempreg", "eps_min", "0.001"),
    chose("sweeps-tempreg", "eps_decay_steps", "28800"),
    chose("sweeps-tempreg", "memory_size", "57600"),
    chose("sweeps-tempreg", "batch_size", "256"),
    chose("sweeps-tempreg", "target_update", "14400"),
];

/// What the dissertation reports for the final agent of `env` on `scenario`, in its
/// own words and units, composed from [`READINGS`]: MountainCar as "MCV1 score,
/// success" ("fails" where it names no score and no agent succeeds); temperature as
/// "control / preheating (heater/cooler/window, energy per step)".
pub fn published(env: &str, scenario: &str) -> Option<String> {
    let value = |metric: &str| {
        READINGS
            .iter()
            .find(|r| r.env == env && matches!(r.at, At::Test(s) if s == scenario) && r.metric == metric)
            .map(|r| r.value)
    };
    let percent = |x: f64| format!("{:.0}", x * 100.0);
    if env.starts_with("mountaincar") {
        let success = value("success_rate")?;
        return Some(match value("mean_reward") {
            Some(score) => format!(
                "{}, {}%",
                minus(score),
                if success == 0.955 { "95.5".into() } else { percent(success) }
            ),
            None => "fails".to_owned(),
        });
    }
    let mut text = format!("{}% / {}%", percent(value("control_score")?), percent(value("preheat_score")?));
    let components = ["heater", "cooler", "window"].map(&value);
    let energy = value("energy_per_step").map(|e| format!("{e:.2}"));
    match (components, energy) {
        ([Some(h), Some(c), Some(w)], Some(e)) => {
            text += &format!(" ({}/{}/{}%, {e})", percent(h), percent(c), percent(w))
        }
        ([Some(h), Some(c), Some(w)], None) => {
            text += &format!(" ({}/{}/{}%)", percent(h), percent(c), percent(w))
        }
        (_, Some(e)) => text += &format!(" (energy {e})"),
        _ => {}
    }
    Some(text)
}

/// A number with a typographic minus, as the dissertation prints it.
fn minus(x: f64) -> String {
    format!("{x}").replace('-', "−")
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
        assert_eq!(published("mountaincar-v1", "steep").unwrap(), "−139, 95.5%");
        assert_eq!(published("mountaincar-v2", "force-0.05").unwrap(), "fails");
        assert_eq!(published("tempreg-v4.1", "standard").unwrap(), "58% / 52% (34/34/65%, 0.34)");
        assert_eq!(published("tempreg-v4.0", "switch-12").unwrap(), "15% / 53% (energy 0.41)");
        assert_eq!(published("tempreg-v4.1", "hot").unwrap(), "20% / 20% (29/37/76%)");
        assert!(chosen("mountaincar", "batch_size=512") && !chosen("tempreg", "batch_size=512"));
    }
}
