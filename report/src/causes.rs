//! What was measured about the published numbers ours fall short of, beyond the readings
//! the fidelity table compares by itself: each entry names the rows it speaks to (by
//! experiment, configuration, place and metric, under one reading of the open points)
//! and either reads the same number from an experiment that changed one thing, or says
//! in words what a measurement apart found or excluded, with where its evidence is under
//! docs/results. [`crate::fidelity`] shows them beside each row that is not reproduced.

use crate::dissertation::{At, Reading};

/// What an entry says about its rows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Explanation {
    /// The same number read from another experiment's configuration (same place, and
    /// same metric unless `metric` names another reading of it), which differs from the
    /// row's in the one thing `change` names.
    Variant {
        /// The experiment.
        experiment: &'static str,
        /// Its configuration, or where `None` the one named as the row's (an experiment
        /// that repeats the row's whole grid with one thing changed).
        label: Option<&'static str>,
        /// The metric read there in place of the row's, where the one thing changed is
        /// how the metric is counted (`control_score_shown_target`).
        metric: Option<&'static str>,
        /// What it changes, for the table ("a terminal time limit").
        change: &'static str,
    },
    /// The same number read from a configuration of `experiment` trained on another reward
    /// than the row's (`v41_terms` leaves out one of V4.1's terms): shown beside the row,
    /// and not counted, since its agents were not paid what the row's were.
    Ablation {
        /// The experiment.
        experiment: &'static str,
        /// Its configuration.
        label: &'static str,
        /// What it leaves out, for the table ("V4.1 without its +20").
        change: &'static str,
    },
    /// The same number scored by the fixed policy `policy` of `experiment`'s references on
    /// the row's env and scenario (a test row's only): shown beside the row, and not counted,
    /// since a policy that is not trained is no reading of the agents.
    Reference {
        /// The experiment whose `references.csv` has it.
        experiment: &'static str,
        /// The policy, as `eval --policy` names it.
        policy: &'static str,
        /// What it is, for the table ("the reward planned").
        what: &'static str,
    },
    /// A cause measured apart, in words, with its evidence.
    Measured(&'static str),
    /// No cause found: what was measured and excluded, with its evidence.
    Open(&'static str),
}

/// Which of a configuration's rows an entry speaks to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Place {
    /// Every test scenario.
    Tests,
    /// One test scenario.
    Test(&'static str),
    /// Every point read off a curve.
    Curve,
}

/// One entry: the rows it speaks to and what it says.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Cause {
    /// The experiment as SPEC's reading names it.
    pub experiment: &'static str,
    /// The configuration, or every one of the experiment.
    pub label: Option<&'static str>,
    /// Its rows of that configuration.
    pub place: Place,
    /// The metrics, or every one when empty.
    pub metrics: &'static [&'static str],
    /// The readings of the open points whose rows it speaks to, by their experiments'
    /// suffix ("" for SPEC's, "-raw").
    pub suffixes: &'static [&'static str],
    /// What it says about them.
    pub explanation: Explanation,
}

impl Cause {
    /// Whether this entry speaks to `reading` in the table of the reading `suffix`.
    pub fn speaks_to(&self, reading: &Reading, suffix: &str) -> bool {
        let place = match (self.place, reading.at) {
            (Place::Tests, At::Test(_)) => true,
            (Place::Test(scenario), At::Test(at)) => scenario == at,
            (Place::Curve, At::Episode(_) | At::Peak | At::End) => true,
            _ => false,
        };
        place
            && self.experiment == reading.experiment
            && self.label.is_none_or(|label| label == reading.label)
            && (self.metrics.is_empty() || self.metrics.contains(&reading.metric))
            && self.suffixes.contains(&suffix)
    }
}

const FIGURE_4_1: &str = "gap 1 (docs/results, variants-tempreg and algorithms-tempreg-raw): not in \
    the Rust code (a PyTorch DDQN written from SPEC.md alone follows ours), not the time limit, \
    the +20's step, Adam's ε, a later start or the countdown over the seed's range; raw inputs lift all four algorithms and leave \
    each 62–118 below its published reading, and with the final preset's parameters as well \
    they end at -110 to -128 (algorithms-tempreg-final-raw), DDQN not the highest, PER not clearly worst; \
    episodes started at their first target lift all four by 72-87 and keep SPEC's order, PER \
    highest at the end (algorithms-tempreg-first-target), and with raw inputs as well they end \
    at -99.5 (DDQN, the highest) to -120.6 (PER, the lowest; algorithms-tempreg-raw-first-target); \
    not the reward's scale: an agent with the published V4.1 test figures earns -29 to -87 under \
    SPEC's reward (seeds-tempreg-final/return-parts.csv) and a planner of it -24 (final-tempreg's \
    references), so the curves' gap is the agents' (gap 2)";

/// Every reading's table: SPEC's and those of `crate::fidelity::READINGS_OF_OPEN_POINTS`.
const EVERY_READING: &[&str] = &["", "-raw", "-first-target", "-raw-first-target"];

/// The seed's range for the countdown (section 4.2), where SPEC scales it over [1, 24].
const SEED_COUNTDOWN_RANGE: &str = "the countdown scaled over the seed's range {1, …, 288}";
/// The `inside_start = "first-target"` reading's change, for the table.
const FIRST_TARGET_START: &str = "episodes started at their first target";

/// Figure 4.1's DDQN curve (SPEC's reading) beside the configuration `label` of
/// `experiment`, the same base-preset DDQN with `change`.
const fn figure_4_1_ddqn(experiment: &'static str, label: &'static str, change: &'static str) -> Cause {
    Cause {
        experiment: "algorithms-tempreg",
        label: Some("ddqn"),
        place: Place::Curve,
        metrics: &[],
        suffixes: &[""],
        explanation: Explanation::Variant { experiment, label: Some(label), metric: None, change },
    }
}

/// Figure 4.1's four curves, in the tables of the readings `suffixes` names, beside the
/// same grid of `experiment`, which differs from theirs in `change`.
const fn figure_4_1_grid(
    suffixes: &'static [&'static str],
    experiment: &'static str,
    change: &'static str,
) -> Cause {
    Cause {
        experiment: "algorithms-tempreg",
        label: None,
        place: Place::Curve,
        metrics: &[],
        suffixes,
        explanation: Explanation::Variant { experiment, label: None, metric: None, change },
    }
}

/// Table 4.2's target-copy curve, in the tables of the readings `suffixes` names, beside
/// the configuration `label` of `experiment`, which differs from it in `change`.
const fn target_copy_curve(
    suffixes: &'static [&'static str],
    experiment: &'static str,
    label: &'static str,
    change: &'static str,
) -> Cause {
    Cause {
        experiment: "sweeps-tempreg",
        label: Some("target_update=28800"),
        place: Place::Curve,
        metrics: &[],
        suffixes,
        explanation: Explanation::Variant { experiment, label: Some(label), metric: None, change },
    }
}

/// The tests of the final agents of `final-tempreg`'s configuration `agent` ("v4.0",
/// "v4.1"), in the table of the reading `suffixes` names, beside those of the configuration
/// `label` of `experiment`, which differs from them in `change`.
const fn final_tests(
    agent: &'static str,
    suffixes: &'static [&'static str],
    experiment: &'static str,
    label: &'static str,
    change: &'static str,
) -> Cause {
    Cause {
        experiment: "final-tempreg",
        label: Some(agent),
        place: Place::Tests,
        metrics: &[],
        suffixes,
        explanation: Explanation::Variant { experiment, label: Some(label), metric: None, change },
    }
}

/// The tests of `final-tempreg`'s final V4.1 agents (SPEC's reading) beside those of the
/// configuration `label` of `terms-tempreg-final`, trained on V4.1 with one term left out
/// (`change`).
const fn v41_ablation(label: &'static str, change: &'static str) -> Cause {
    Cause {
        experiment: "final-tempreg",
        label: Some("v4.1"),
        place: Place::Tests,
        metrics: &[],
        suffixes: &[""],
        explanation: Explanation::Ablation { experiment: "terms-tempreg-final", label, change },
    }
}

/// The final agents' control scores, in the table of the reading `suffixes` names, beside
/// the same agents' (trained again in `experiment`) counted against the target the next
/// observation shows (docs/choices.md, the open point in a metric).
const fn shown_target_control(suffixes: &'static [&'static str], experiment: &'static str) -> Cause {
    Cause {
        experiment: "final-tempreg",
        label: None,
        place: Place::Tests,
        metrics: &["control_score"],
        suffixes,
        explanation: Explanation::Variant {
            experiment,
            label: None,
            metric: Some("control_score_shown_target"),
            change: "control counted at the target the next observation shows",
        },
    }
}

/// `experiment`'s reference `policy` (`what` it is) beside every temperature test row of
/// `final-tempreg`, under each reading.
const fn planner_beside_tests(experiment: &'static str, policy: &'static str, what: &'static str) -> Cause {
    Cause {
        experiment: "final-tempreg",
        label: None,
        place: Place::Tests,
        metrics: &[],
        suffixes: EVERY_READING,
        explanation: Explanation::Reference { experiment, policy, what },
    }
}

/// The text of an entry for a V4.1 row whose agents leave their reward's plan on
/// `scenario` (reward-freedom-tempreg-final): what the plan would do on their own states
/// (`plan`), what a policy within 0.05 of it spends there (`range`), what the agents do
/// (`agents`), and their share of steps more than 0.5 below the plan's best there (`off`)
/// and on the standard scenario (`standard`), in percent.
macro_rules! leaves_v41_plan {
    ($scenario:literal, $plan:literal, $range:literal, $agents:literal, $off:literal, $standard:literal) => {
        concat!(
            "the agents leave their reward here (reward-freedom-tempreg-final, 200 episodes per agent): on \
             the states they reach on ",
            $scenario,
            ", V4.1's reward planned would spend ",
            $plan,
            ", and a policy within 0.05 of the plan's best at every step spends ",
            $range,
            "; the agents spend ",
            $agents,
            ", taking an action the plan values more than 0.5 below its best at ",
            $off,
            "% of the steps, against ",
            $standard,
            "% on the standard scenario"
        )
    };
}

/// The text of an entry for a row that `reward` does not set (reward-freedom-tempreg-final):
/// how a policy within 0.05 of its plan's best at every step `uses` `what` on the agents'
/// own `scenario` states, and on the planner's own episodes (`own`), then the rest.
macro_rules! left_free {
    ($reward:literal, $what:literal, $uses:literal, $scenario:literal, $own:literal, $rest:literal) => {
        concat!(
            $reward,
            "'s reward leaves ",
            $what,
            " free here (reward-freedom-tempreg-final, 200 episodes per agent): a policy within 0.05 of \
             its plan's best at every step ",
            $uses,
            " on the agents' own ",
            $scenario,
            " states (",
            $own,
            " on the planner's own episodes); ",
            $rest
        )
    };
}

/// A cause measured apart (`text`) of the `metrics` of `final-tempreg`'s configuration
/// `agent` on `scenario`, in the tables of the readings `suffixes` names.
const fn measured_test(
    agent: &'static str,
    scenario: &'static str,
    metrics: &'static [&'static str],
    suffixes: &'static [&'static str],
    text: &'static str,
) -> Cause {
    Cause {
        experiment: "final-tempreg",
        label: Some(agent),
        place: Place::Test(scenario),
        metrics,
        suffixes,
        explanation: Explanation::Measured(text),
    }
}

/// The text of an entry for a control row whose agents hold the band less than their
/// `reward` asks on `scenario` (reward-freedom-tempreg-final): the share of steps its plan
/// would hold on their own states under each of the four readings (`plan`), how far from
/// it any policy within 0.05 of the plan's best at every step can be (`width`, in points),
/// the agents' shares (`agents`) and the `published` figure.
macro_rules! below_plan {
    ($reward:literal, $scenario:literal, $plan:literal, $width:literal, $agents:literal, $published:literal) => {
        concat!(
            "the agents hold the band less than their reward asks (reward-freedom-tempreg-final, 200 \
             episodes per agent): on the states they reach on ",
            $scenario,
            ", ",
            $reward,
            "'s reward planned would hold it on ",
            $plan,
            " of the steps (SPEC's reading, raw observations, the first target, both), and every policy \
             within 0.05 of the plan's best at every step within ",
            $width,
            " points of that; the agents hold it on ",
            $agents,
            " (published ",
            $published,
            ")"
        )
    };
}

/// A cause measured apart (`text`) of the control score of `final-tempreg`'s configuration
/// `agent` on `scenario`, under every reading.
const fn holds_below_plan(agent: &'static str, scenario: &'static str, text: &'static str) -> Cause {
    measured_test(agent, scenario, &["control_score"], EVERY_READING, text)
}

/// Every entry, in the order their texts are shown.
pub static CAUSES: [Cause; 115] = [
    Cause {
        experiment: "final-mountaincar",
        label: Some("mcv1"),
        place: Place::Test("force-0.05"),
        metrics: &["mean_reward", "success_rate"],
        suffixes: &["-raw"],
        explanation: Explanation::Measured(
            "every raw network pushes left at the velocity cap (0.07) all along the track's left \
             half but for raw seed 2's coasting at -0.9 and -0.8, a speed the standard track's \
             greedy episodes never reach, so each push right is undone the next step; \
             the agents that solve force-0.05 push right or coast there \
             (final-mountaincar-raw/actions-at-the-velocity-cap.csv)",
        ),
    },
    Cause {
        experiment: "final-mountaincar",
        label: Some("mcv1"),
        place: Place::Curve,
        metrics: &[],
        suffixes: &[""],
        explanation: Explanation::Variant {
            experiment: "variants-mcv1-final",
            label: Some("time-limit-terminal"),
            metric: None,
            change: "a terminal time limit",
        },
    },
    Cause {
        experiment: "final-mountaincar",
        label: Some("mcv1"),
        place: Place::Curve,
        metrics: &[],
        suffixes: &["-raw"],
        explanation: Explanation::Variant {
            experiment: "variants-mcv1-final",
            label: Some("both"),
            metric: None,
            change: "a terminal time limit as well",
        },
    },
    Cause {
        experiment: "final-mountaincar",
        label: Some("mcv1"),
        place: Place::Curve,
        metrics: &[],
        suffixes: &["-raw"],
        explanation: Explanation::Measured(
            "the published peak is one run's (\"near -100 … but this behaviour is inconsistent\", \
             section 3.3; \"can reach -105 reward, but not consistently\", section 3.4): each raw \
             seed's own curve peaks at -101.5 to -113.2 (mean -106.5; within 10 of -100 in 4 of 5), \
             at episodes 1250 to 1400, so the mean over seeds peaks lower \
             (final-mountaincar-raw/mcv1/seed-*/validation.csv)",
        ),
    },
    Cause {
        experiment: "algorithms-mountaincar",
        label: None,
        place: Place::Curve,
        metrics: &[],
        suffixes: &[""],
        explanation: Explanation::Measured(
            "the goal is found late: at the final preset 21 of 25 DDQN seeds never reach it by \
             episode 500 under SPEC's reading, where 25 of 25 reach it with a terminal time limit \
             and 23 of 25 with raw inputs (gap 4, variants-mcv1-first-goal)",
        ),
    },
    figure_4_1_ddqn("countdown-onehot-tempreg", "countdown-one-hot", "a one-hot countdown"),
    figure_4_1_ddqn("countdown-range-tempreg", "countdown-seed-range", SEED_COUNTDOWN_RANGE),
    // Figure 4.1 with both readings, one thing from each of theirs (gap 1).
    figure_4_1_grid(&["-raw"], "algorithms-tempreg-raw-first-target", FIRST_TARGET_START),
    figure_4_1_grid(&["-first-target"], "algorithms-tempreg-raw-first-target", "raw observations"),
    // Figure 4.1 as if drawn with the parameters chosen after it (gap 1).
    figure_4_1_grid(&["-raw"], "algorithms-tempreg-final-raw", "the final preset's parameters"),
    Cause {
        experiment: "algorithms-tempreg",
        label: None,
        place: Place::Curve,
        metrics: &[],
        suffixes: EVERY_READING,
        explanation: Explanation::Open(FIGURE_4_1),
    },
    target_copy_curve(&[""], "target-copy-tempreg-raw", "target_update=28800", "raw observations"),
    target_copy_curve(
        &["-first-target"],
        "sweeps-tempreg-raw-first-target",
        "target_update=28800",
        "raw observations",
    ),
    // The sweep as if it had started from the choices made before it (gap 1).
    target_copy_curve(
        &[""],
        "target-copy-tempreg-final",
        "spec",
        "the other parameters at their final values",
    ),
    target_copy_curve(
        &[""],
        "target-copy-tempreg-final",
        "raw",
        "raw observations and the other parameters at their final values",
    ),
    Cause {
        experiment: "sweeps-tempreg",
        label: None,
        place: Place::Curve,
        metrics: &[],
        suffixes: &["", "-first-target", "-raw-first-target"],
        explanation: Explanation::Open(FIGURE_4_1),
    },
    final_tests("v4.1", &[""], "countdown-onehot-tempreg-final", "countdown-one-hot", "a one-hot countdown"),
    final_tests(
        "v4.1",
        &[""],
        "countdown-onehot-tempreg-final",
        "one-hot-and-countdown",
        "the countdown one-hot and scaled",
    ),
    // V4.0's reward changes at countdown 8, which SPEC's scaled countdown sets close to 9.
    final_tests(
        "v4.0",
        &[""],
        "countdown-onehot-tempreg-final-v40",
        "countdown-one-hot",
        "a one-hot countdown",
    ),
    final_tests(
        "v4.0",
        &[""],
        "countdown-onehot-tempreg-final-v40",
        "one-hot-and-countdown",
        "the countdown one-hot and scaled",
    ),
    final_tests(
        "v4.1",
        &["-raw"],
        "variants-tempreg-final-raw",
        "bonus-shows-1",
        "the +20 on the step whose observation shows 1",
    ),
    final_tests(
        "v4.1",
        &["-raw"],
        "variants-tempreg-final-raw",
        "time-limit-terminal",
        "a terminal time limit",
    ),
    final_tests("v4.1", &[""], "countdown-range-tempreg-final", "v4.1", SEED_COUNTDOWN_RANGE),
    final_tests("v4.0", &[""], "countdown-range-tempreg-final", "v4.0", SEED_COUNTDOWN_RANGE),
    final_tests("v4.1", &[""], "learning-rate-tempreg-final", "v4.1", "Adam's learning rate 1e-3"),
    final_tests(
        "v4.1",
        &[""],
        "learning-rate-tempreg-final",
        "v4.1-lr-2.5e-3",
        "Adam's learning rate 2.5e-3",
    ),
    final_tests(
        "v4.1",
        &[""],
        "learning-rate-decay-tempreg-final",
        "v4.1-lr-decay",
        "Adam's learning rate decaying to 2.5e-5",
    ),
    final_tests(
        "v4.1",
        &[""],
        "learning-rate-decay-tempreg-final",
        "v4.1-lr-2.5e-3-decay",
        "Adam's learning rate 2.5e-3 decaying to 2.5e-5",
    ),
    final_tests(
        "v4.1",
        &[""],
        "learning-rate-decay-tempreg-final",
        "v4.1-dueling-lr-decay",
        "Duelling DDQN, Adam's learning rate decaying to 2.5e-5",
    ),
    final_tests(
        "v4.1",
        &["-raw"],
        "learning-rate-decay-tempreg-final-raw",
        "v4.1-raw-lr-decay",
        "Adam's learning rate decaying to 2.5e-5",
    ),
    final_tests(
        "v4.1",
        &["-raw-first-target"],
        "learning-rate-decay-tempreg-final-raw",
        "v4.1-raw-first-target-lr-decay",
        "Adam's learning rate decaying to 2.5e-5",
    ),
    final_tests("v4.1", &[""], "batch-tempreg-final", "v4.1-batch-1024", "minibatches of 1024"),
    final_tests("v4.1", &[""], "wide-tempreg-final", "v4.1-hidden-256-256", "hidden layers of 256 and 256"),
    final_tests(
        "v4.1",
        &["-raw"],
        "raw-wide-tempreg-final",
        "raw-hidden-256-256",
        "hidden layers of 256 and 256",
    ),
    final_tests("v4.1", &[""], "exploration-tempreg-final", "v4.1-eps-0.05", "ε 0.05 after the decay"),
    final_tests(
        "v4.1",
        &[""],
        "replay-loss-tempreg-final",
        "v4.1-memory-230400",
        "a memory of 230,400 transitions",
    ),
    final_tests("v4.1", &[""], "replay-loss-tempreg-final", "v4.1-huber", "Huber's loss"),
    final_tests("v4.1", &[""], "horizon-tempreg-final", "v4.1-gamma-0.95", "γ 0.95 (SPEC: 0.99)"),
    final_tests("v4.1", &[""], "horizon-tempreg-final", "v4.1-gamma-0.9", "γ 0.9 (SPEC: 0.99)"),
    final_tests("v4.0", &[""], "horizon-tempreg-final", "v4.0-gamma-0.9", "γ 0.9 (SPEC: 0.99)"),
    final_tests("v4.1", &["-raw"], "inside-start-tempreg-final-raw", "v4.1-first-target", FIRST_TARGET_START),
    // The first-target agents with raw observations as well (the pair's reading).
    final_tests("v4.1", &["-first-target"], "final-tempreg-raw-first-target", "v4.1", "raw observations"),
    final_tests("v4.0", &["-first-target"], "final-tempreg-raw-first-target", "v4.0", "raw observations"),
    // Prioritised replay, for the +20's rare large errors (gap 2), from either start.
    final_tests("v4.1", &[""], "per-tempreg-final", "v4.1-per", "PER DDQN"),
    final_tests("v4.1", &["-first-target"], "per-tempreg-final", "v4.1-per-first-target", "PER DDQN"),
    final_tests("v4.0", &["-raw"], "inside-start-tempreg-final-raw", "v4.0-first-target", FIRST_TARGET_START),
    final_tests(
        "v4.1",
        &[""],
        "gamma-rise-tempreg-final",
        "v4.1-gamma-0.9-to-0.99",
        "γ rising from 0.9 to 0.99 over the run",
    ),
    final_tests(
        "v4.1",
        &[""],
        "gamma-rise-tempreg-final",
        "v4.1-gamma-0.9-to-0.99-by-750",
        "γ rising from 0.9 to 0.99 by episode 750",
    ),
    v41_ablation("v4.1-without-energy", "V4.1 without its energy term"),
    v41_ablation("v4.1-without-bonus", "V4.1 without its +20"),
    final_tests("v4.1", &[""], "nstep-tempreg-final", "v4.1-n3", "3-step returns"),
    final_tests("v4.1", &[""], "nstep-tempreg-final", "v4.1-n8", "8-step returns"),
    final_tests(
        "v4.1",
        &[""],
        "nstep-lr-tempreg-final",
        "v4.1-n3-lr-2.5e-3",
        "3-step returns and Adam's learning rate 2.5e-3",
    ),
    final_tests("v4.1", &[""], "advantage-tempreg-final", "v4.1-al0.5", "advantage learning, α 0.5"),
    final_tests("v4.1", &[""], "advantage-tempreg-final", "v4.1-al0.9", "advantage learning, α 0.9"),
    final_tests("v4.1", &[""], "dueling-tempreg-final", "v4.1-dueling", "Duelling DDQN"),
    final_tests(
        "v4.1",
        &[""],
        "dueling-target-copy-tempreg-final",
        "v4.1-dueling-copy-28800",
        "Duelling DDQN, a target copy every 28,800 steps",
    ),
    final_tests(
        "v4.1",
        &[""],
        "dueling-target-copy-57600-tempreg-final",
        "v4.1-dueling-copy-57600",
        "Duelling DDQN, a target copy every 57,600 steps",
    ),
    final_tests(
        "v4.1",
        &[""],
        "dueling-target-copy-43200-tempreg-final",
        "v4.1-dueling-copy-43200",
        "Duelling DDQN, a target copy every 43,200 steps",
    ),
    final_tests(
        "v4.1",
        &[""],
        "dueling-copy-57600-nstep-tempreg-final",
        "v4.1-dueling-copy-57600-n3",
        "Duelling DDQN, a target copy every 57,600 steps, 3-step returns",
    ),
    final_tests(
        "v4.1",
        &[""],
        "dueling-polyak-tempreg-final",
        "v4.1-dueling-polyak-0.0035",
        "Duelling DDQN, Polyak-averaged targets (τ 0.0035 every 100 steps)",
    ),
    final_tests(
        "v4.1",
        &["-raw"],
        "updates-tempreg-final-raw",
        "two-updates-per-step",
        "two updates per env step",
    ),
    final_tests("v4.1", &["-raw"], "raw-combinations-tempreg-final", "raw-dueling", "Duelling DDQN"),
    final_tests("v4.1", &["-raw"], "raw-combinations-tempreg-final", "raw-n3", "3-step returns"),
    final_tests(
        "v4.1",
        &["-raw"],
        "raw-combinations-tempreg-final",
        "raw-dueling-copy-57600",
        "Duelling DDQN, a target copy every 57,600 steps",
    ),
    final_tests(
        "v4.1",
        &["-raw"],
        "raw-copy-57600-nstep-tempreg-final",
        "raw-dueling-copy-57600-n3",
        "Duelling DDQN, a target copy every 57,600 steps, 3-step returns",
    ),
    // The same agents over 10 seeds where the row has 5 (gap 2).
    final_tests("v4.1", &[""], "seeds-tempreg-final", "spec", "10 seeds"),
    final_tests("v4.1", &["-raw"], "seeds-tempreg-final", "observations-raw", "10 seeds"),
    final_tests("v4.0", &[""], "seeds-tempreg-final", "v4.0", "10 seeds"),
    final_tests("v4.0", &["-raw"], "seeds-tempreg-final", "v4.0-observations-raw", "10 seeds"),
    shown_target_control(&[""], "shown-target-tempreg-final"),
    shown_target_control(&["-raw"], "shown-target-tempreg-final-raw"),
    // What the reward asks for: a policy that plans it from the observation (docs/results,
    // "Reference controllers"), beside every temperature test of each reading, and the same
    // planner from the first target: the band the start gives by itself.
    planner_beside_tests("final-tempreg", "planner", "the reward planned from the observation"),
    planner_beside_tests(
        "final-tempreg-first-target",
        "planner-first-target",
        "the reward planned from the observation, episodes started at their first target",
    ),
    // What the band is bounded by under this network, these inputs and γ (gap 2, "At every
    // horizon, the band the agents hold is the one the value fit holds").
    measured_test(
        "v4.1",
        "standard",
        &["control_score"],
        &["", "-raw"],
        "the band is what the network's value fit holds with the reward's optimum given: \
             regressed on the planner's values with Q-learning's data and steps and no \
             bootstrapping (imitation-tempreg, one-value-window), SPEC's network holds 53.2 and \
             49.6% at γ 0.99 (2 seeds; the agents 50.8%), 59.0 and 54.3% at γ 0.9 (57.1%), with \
             raw inputs 56.1 and 52.2% (54.5%), the planner 65.5%; the values spread across \
             states about 58 times the band's median gap between actions",
    ),
    measured_test(
        "v4.0",
        "standard",
        &["control_score"],
        &[""],
        "the band is what the network's value fit holds with the reward's optimum given: \
             regressed on the V4.0 planner's values with Q-learning's data and steps and no \
             bootstrapping (imitation-tempreg, v40-one-value-window), SPEC's network holds 47.1 \
             and 43.9% (2 seeds; the agents 46.3%), the planner 52.7%",
    ),
    // What each reward asks of the agents on the states they reach, and what it leaves
    // free (docs/results, gap 2, "What the reward leaves free"): the planner's values of
    // every action on the agents' own greedy test states.
    measured_test(
        "v4.1",
        "fast-small",
        &["energy_per_step", "heater", "cooler"],
        &[""],
        leaves_v41_plan!(
            "fast-small",
            "0.236 per step, heater and cooler on 24.6 and 22.5% of the steps (published 0.21, 22 and 18%)",
            "0.210-0.325",
            "0.366, heater and cooler on 35.8 and 37.5%",
            "43.1",
            "24.9"
        ),
    ),
    measured_test(
        "v4.1",
        "fast-small",
        &["energy_per_step", "heater", "cooler"],
        &["-raw"],
        leaves_v41_plan!(
            "fast-small",
            "0.246 per step, heater and cooler on 27.4 and 21.8% of the steps (published 0.21, 22 and 18%)",
            "0.216-0.342",
            "0.365, heater and cooler on 36.1 and 36.9%",
            "36.4",
            "18.8"
        ),
    ),
    measured_test(
        "v4.1",
        "fast-small",
        &["energy_per_step", "heater", "cooler"],
        &["-first-target"],
        leaves_v41_plan!(
            "fast-small",
            "0.190 per step, heater and cooler on 21.5 and 16.6% of the steps (published 0.21, 22 and 18%)",
            "0.163-0.289",
            "0.327, heater and cooler on 31.1 and 34.2%",
            "44.9",
            "23.6"
        ),
    ),
    measured_test(
        "v4.1",
        "fast-small",
        &["energy_per_step", "heater", "cooler", "window"],
        &["-raw-first-target"],
        leaves_v41_plan!(
            "fast-small",
            "0.223 per step, heater and cooler on 23.7 and 20.9% of the steps (published 0.21, 22 and 18%), \
             with the window open 80.2%, which V4.1 pays +0.5 a step (published 42%)",
            "0.190-0.327",
            "0.323, heater and cooler on 32.2 and 32.4%, the window 58.1%",
            "32.3",
            "18.3"
        ),
    ),
    measured_test(
        "v4.1",
        "switch-12",
        &["energy_per_step"],
        &[""],
        leaves_v41_plan!(
            "switch-12",
            "0.326 per step",
            "0.314-0.352 (on the planner's own episodes 0.407, 0.396-0.422: the published 0.37 lies between)",
            "0.419",
            "38.6",
            "24.9"
        ),
    ),
    measured_test(
        "v4.1",
        "switch-12",
        &["energy_per_step"],
        &["-first-target"],
        leaves_v41_plan!(
            "switch-12",
            "0.318 per step",
            "0.303-0.348 (on the planner's own episodes 0.403, 0.390-0.419: the published 0.37 lies between)",
            "0.416",
            "41.5",
            "23.6"
        ),
    ),
    measured_test(
        "v4.1",
        "switch-12",
        &["energy_per_step"],
        &["-raw-first-target"],
        leaves_v41_plan!(
            "switch-12",
            "0.326 per step",
            "0.308-0.356 (on the planner's own episodes 0.403, 0.390-0.419: the published 0.37 lies between)",
            "0.396",
            "29.1",
            "18.3"
        ),
    ),
    measured_test(
        "v4.1",
        "small-changes",
        &["energy_per_step"],
        &["-raw"],
        left_free!(
            "V4.1",
            "the energy",
            "spends 0.234-0.356 per step",
            "small-changes",
            "0.284-0.391",
            "the published 0.26 and the agents' 0.321 lie in both"
        ),
    ),
    measured_test(
        "v4.1",
        "small-changes",
        &["energy_per_step"],
        &["-first-target"],
        left_free!(
            "V4.1",
            "the energy",
            "spends 0.198-0.339 per step",
            "small-changes",
            "0.275-0.388",
            "the published 0.26 and the agents' 0.287 lie in both"
        ),
    ),
    measured_test(
        "v4.1",
        "small-changes",
        &["energy_per_step"],
        &["-raw-first-target"],
        left_free!(
            "V4.1",
            "the energy",
            "spends 0.196-0.340 per step",
            "small-changes",
            "0.275-0.388",
            "the published 0.26 and the agents' 0.319 lie in both"
        ),
    ),
    measured_test(
        "v4.1",
        "standard",
        &["energy_per_step"],
        &["-raw"],
        left_free!(
            "V4.1",
            "the energy",
            "spends 0.240-0.337 per step",
            "standard",
            "0.328-0.398, the plan itself 0.355",
            "the published 0.34 and the agents' 0.358 lie in the second"
        ),
    ),
    measured_test(
        "v4.1",
        "standard",
        &["energy_per_step"],
        &["-raw-first-target"],
        left_free!(
            "V4.1",
            "the energy",
            "spends 0.231-0.339 per step",
            "standard",
            "0.318-0.394, the plan itself 0.347",
            "the published 0.34 and the agents' 0.346 lie in the second"
        ),
    ),
    measured_test(
        "v4.0",
        "fast-small",
        &["heater"],
        &[""],
        left_free!(
            "V4.0",
            "the heater",
            "has it on 10.5-39.7% of the steps",
            "fast-small",
            "19.5-42.2%",
            "the published 20% and the agents' 31.3% lie in both, and the agents take an action the plan \
             values more than 0.5 below its best at 3.8% of the steps"
        ),
    ),
    measured_test(
        "v4.0",
        "fast-small",
        &["heater"],
        &["-raw"],
        left_free!(
            "V4.0",
            "the heater",
            "has it on 14.0-41.4% of the steps",
            "fast-small",
            "19.5-42.2%",
            "the published 20% and the agents' 30.0% lie in both, and the agents take an action the plan \
             values more than 0.5 below its best at 3.4% of the steps"
        ),
    ),
    measured_test(
        "v4.0",
        "fast-small",
        &["heater"],
        &["-first-target"],
        left_free!(
            "V4.0",
            "the heater",
            "has it on 7.5-39.2% of the steps",
            "fast-small",
            "17.9-42.2%",
            "the published 20% and the agents' 29.7% lie in both, and the agents take an action the plan \
             values more than 0.5 below its best at 3.1% of the steps"
        ),
    ),
    measured_test(
        "v4.0",
        "fast-small",
        &["heater"],
        &["-raw-first-target"],
        left_free!(
            "V4.0",
            "the heater",
            "has it on 10.8-41.4% of the steps",
            "fast-small",
            "17.9-42.2%",
            "the published 20% and the agents' 27.2% lie in both, and the agents take an action the plan \
             values more than 0.5 below its best at 4.4% of the steps"
        ),
    ),
    measured_test(
        "v4.0",
        "hot",
        &["cooler", "window"],
        &[""],
        left_free!(
            "V4.0",
            "the cooler and the window",
            "has the cooler on 28.9-41.7% and the window open 35.9-65.3% of the steps",
            "hot",
            "26.8-37.7% and 36.1-63.7%",
            "the agents' 31.9 and 43.7% lie in both, as does the published window's 60%, and the published \
             cooler's 26% lies 1-3 points below them, inside what a policy within 0.5 at every step uses \
             (19.1-68.2%); the plan itself, on the agents' states, uses the cooler 31.5% and the window 56.7%"
        ),
    ),
    measured_test(
        "v4.0",
        "hot",
        &["cooler", "window"],
        &["-first-target"],
        left_free!(
            "V4.0",
            "the cooler and the window",
            "has the cooler on 28.0-41.1% and the window open 33.9-63.9% of the steps",
            "hot",
            "26.8-37.7% and 36.1-63.7%",
            "the agents' 31.2 and 47.5% lie in both, as does the published window's 60%, and the published \
             cooler's 26% lies 1-2 points below them, inside what a policy within 0.5 at every step uses \
             (17.7-63.8%); the plan itself, on the agents' states, uses the cooler 30.8% and the window 54.8%"
        ),
    ),
    measured_test(
        "v4.0",
        "hot",
        &["cooler", "window"],
        &["-raw-first-target"],
        "these agents leave V4.0's reward in the hot climate (reward-freedom-tempreg-final, 200 episodes \
         per agent): they take an action its plan values more than 0.5 below its best at 51.7% of the \
         steps, against 3.1% on the standard scenario; on their states the plan would use the cooler \
         39.0% and the window 52.6% (theirs 42.7 and 48.5%, published 26 and 60%), and on the planner's \
         own episodes a policy within 0.05 of its best at every step uses them 26.8-37.7% and 36.1-63.7%",
    ),
    measured_test(
        "v4.0",
        "standard",
        &["window"],
        &["-raw"],
        left_free!(
            "V4.0",
            "the window",
            "has it open 32.6-60.5% of the steps",
            "standard",
            "33.3-57.5%",
            "the published 48% and the agents' 43.8% lie in both"
        ),
    ),
    measured_test(
        "v4.0",
        "standard",
        &["window"],
        &["-first-target"],
        left_free!(
            "V4.0",
            "the window",
            "has it open 31.4-60.6% of the steps",
            "standard",
            "33.3-58.5%",
            "the published 48% and the agents' 45.0% lie in both"
        ),
    ),
    // V4.0 asks nothing within 1.5° of the next target in the last 8 steps, and after the
    // switch pays +0.5 a step in the band: landing within 0.5° is worth at most about that.
    measured_test(
        "v4.0",
        "switch-144",
        &["preheat_score"],
        &[""],
        left_free!(
            "V4.0",
            "the landing within 0.5° of the new target",
            "lands there at 46.3-70.2% of the switches",
            "switch-144",
            "26.5-40.8%",
            "the agents' 64.8% lies in the first and the published 75% 5 points above it, and one within \
             0.5 (one step's +0.5 in the band) at every switch step lands there at 2.3-91.3%; the plan \
             itself lands there at 61.9% of the agents' switches and 35.8% of its own. On switch-144 these \
             agents take an action the plan values more than 0.5 below its best at 54.2% of the steps, \
             against 6.3% on the standard scenario"
        ),
    ),
    measured_test(
        "v4.0",
        "switch-144",
        &["preheat_score"],
        &["-raw"],
        left_free!(
            "V4.0",
            "the landing within 0.5° of the new target",
            "lands there at 41.4-65.6% of the switches",
            "switch-144",
            "26.5-40.8%",
            "the agents' 68.5% lies 3 points above the first and the published 75% 9 points above it, and \
             one within 0.5 (one step's +0.5 in the band) at every switch step lands there at 2.1-86.4%; \
             the plan itself lands there at 56.7% of the agents' switches and 35.8% of its own. On \
             switch-144 these agents take an action the plan values more than 0.5 below its best at 60.5% \
             of the steps, against 3.2% on the standard scenario"
        ),
    ),
    measured_test(
        "v4.0",
        "switch-144",
        &["preheat_score"],
        &["-first-target"],
        left_free!(
            "V4.0",
            "the landing within 0.5° of the new target",
            "lands there at 40.4-61.2% of the switches",
            "switch-144",
            "25.5-40.3%",
            "the agents' 65.6% lies 4 points above the first and the published 75% 14 points above it, \
             and one within 0.5 (one step's +0.5 in the band) at every switch step lands there at \
             2.0-77.7%; the plan itself lands there at 52.8% of the agents' switches and 34.5% of its own. \
             On switch-144 these agents take an action the plan values more than 0.5 below its best at \
             69.7% of the steps, against 5.0% on the standard scenario"
        ),
    ),
    measured_test(
        "v4.0",
        "switch-144",
        &["preheat_score"],
        &["-raw-first-target"],
        left_free!(
            "V4.0",
            "the landing within 0.5° of the new target",
            "lands there at 36.3-58.2% of the switches",
            "switch-144",
            "25.5-40.3%",
            "the agents' 55.8% lies in the first and the published 75% 17 points above it, and one within \
             0.5 (one step's +0.5 in the band) at every switch step lands there at 1.8-78.8%; the plan \
             itself lands there at 50.6% of the agents' switches and 34.5% of its own. On switch-144 these \
             agents take an action the plan values more than 0.5 below its best at 62.6% of the steps, \
             against 3.2% on the standard scenario"
        ),
    ),
    measured_test(
        "v4.0",
        "standard",
        &["preheat_score"],
        &["-raw-first-target"],
        left_free!(
            "V4.0",
            "the landing within 0.5° of the new target",
            "lands there at 39.5-78.9% of the switches",
            "standard",
            "37.4-59.5%",
            "the published 68% and the agents' 60.5% lie in the first; the plan itself lands there at \
             64.1% of the agents' switches and 54.5% of its own"
        ),
    ),
    // Either reward pins the share of steps in the band on the agents' own states far more
    // tightly than their component use; the agents fall short of it.
    holds_below_plan(
        "v4.1",
        "standard",
        below_plan!(
            "V4.1",
            "standard",
            "62.1, 64.3, 67.8 and 68.4%",
            "0.2",
            "51.1, 54.8, 57.3 and 59.1%",
            "58%"
        ),
    ),
    holds_below_plan(
        "v4.1",
        "switch-12",
        below_plan!(
            "V4.1",
            "switch-12",
            "30.5, 35.2, 33.0 and 37.1%",
            "0.3",
            "20.1, 24.9, 22.1 and 26.5%",
            "26%"
        ),
    ),
    holds_below_plan(
        "v4.1",
        "switch-144",
        below_plan!(
            "V4.1",
            "switch-144",
            "22.4, 28.1, 23.3 and 28.4%",
            "0.2",
            "15.7, 19.0, 15.9 and 19.7%",
            "24%"
        ),
    ),
    holds_below_plan(
        "v4.1",
        "small-changes",
        below_plan!(
            "V4.1",
            "small-changes",
            "76.6, 81.1, 83.7 and 86.5%",
            "0.4",
            "58.0, 64.6, 65.6 and 71.9%",
            "72%"
        ),
    ),
    holds_below_plan(
        "v4.1",
        "fast-small",
        below_plan!(
            "V4.1",
            "fast-small",
            "71.8, 75.7, 74.2 and 81.5%",
            "1.5",
            "46.1, 53.8, 46.6 and 59.2%",
            "59%"
        ),
    ),
    holds_below_plan(
        "v4.0",
        "standard",
        below_plan!(
            "V4.0",
            "standard",
            "52.0, 52.5, 55.8 and 56.1%",
            "1.1",
            "46.6, 50.2, 52.0 and 54.0%",
            "53%"
        ),
    ),
    holds_below_plan(
        "v4.0",
        "switch-12",
        below_plan!(
            "V4.0",
            "switch-12",
            "13.7, 14.4, 14.8 and 15.3%",
            "1.4",
            "10.0, 12.5, 11.5 and 13.6%",
            "15%"
        ),
    ),
    holds_below_plan(
        "v4.0",
        "small-changes",
        below_plan!(
            "V4.0",
            "small-changes",
            "66.5, 67.9, 71.2 and 71.1%",
            "4.0",
            "56.6, 63.2, 62.9 and 64.5%",
            "61%"
        ),
    ),
    holds_below_plan(
        "v4.0",
        "hot",
        below_plan!("V4.0", "hot", "53.5, 47.0, 53.7 and 34.9%", "1.1", "44.4, 35.9, 47.5 and 25.8%", "33%"),
    ),
    // The ±0.5° score is no part of V4.1's reward, which pays for 1° (docs/results, "What
    // SPEC's rewards ask for"); SPEC's table settles its rows elsewhere.
    measured_test(
        "v4.1",
        "standard",
        &["preheat_score"],
        &["-raw", "-first-target", "-raw-first-target"],
        "the ±0.5° score is not what V4.1 pays for: its +20 asks for 1° at the switch step, and V4.1's \
         reward planned lands within 0.5° at 3.3% of the standard scenario's switches while meeting 1° \
         at 91.0% (from the first target 3.2 and 93.0%; final-tempreg's and final-tempreg-first-target's \
         references): the published 52% and ours are by-products of how an agent gets there",
    ),
    measured_test(
        "v4.1",
        "switch-144",
        &["preheat_score"],
        &["-raw-first-target"],
        "the ±0.5° score is not what V4.1 pays for: its +20 asks for 1° at the switch step, and V4.1's \
         reward planned from the first target lands within 0.5° at 1.25% of switch-144's switches while \
         meeting 1° at 79.7% (final-tempreg-first-target's references): the published 50% and ours are \
         by-products of how an agent gets there",
    ),
    // Where the +20 is lost: not at the switch step (gap 2, "What the reward leaves free").
    measured_test(
        "v4.1",
        "standard",
        &["preheat_score_1deg"],
        EVERY_READING,
        "the switches are lost before the switch step, and the share follows how closely the agents \
         follow their reward (reward-freedom-tempreg-final, per-agent.csv, 200 episodes per agent): at \
         countdown 1 they give up a +20 still in reach at 0.9-1.8% of the switches (the four readings' \
         means), so nearly all the 17-39% they miss were out of reach by then; over the 20 V4.1 agents \
         of the four readings the ±1° share falls as their actions fall further below the plan's best, \
         at countdowns 5-8 (r = -0.74) and while holding the band at 9 and over (r = -0.86): SPEC's \
         agents a mean 0.88 and 0.28 below it a step, meeting 60.9%, the raw ones 0.49 and 0.19, \
         meeting 82.5%; acting on the mean Q-values of all five seeds (ensembles.csv), the raw agents \
         meet 88.2% and hold the band on 58.0% of the steps, SPEC's 63.7 and 52.3%: the raw seeds' \
         errors are largely their own, SPEC's shared; given the planner's values, the same network \
         meets 90.0 and 90.4% (imitation-tempreg): what the agents lack is the precision their \
         bootstrapped values follow the reward with, and how the dissertation's agent had it is open",
    ),
    Cause {
        experiment: "final-tempreg",
        label: None,
        place: Place::Tests,
        metrics: &[],
        suffixes: EVERY_READING,
        explanation: Explanation::Open(
            "gap 2 (docs/results, asymptote-tempreg and seeds-tempreg-final): training to 3,000 \
             episodes does not close it (one seed per reading), nor do single seeds: of 20 final \
             V4.1 agents (10 seeds, both readings) none holds the band 58% of the standard \
             scenario's steps, of 20 V4.0 agents none 53%; given the planner's values in \
             Q-learning's data and steps, SPEC's network meets 90.0 and 90.4% of V4.1's switches \
             within 1° (imitation-tempreg, one-value-window), where the agents meet 60.9%, and \
             from the first target 87.4 and 93.9% (first-target-one-value-window), where the \
             agents meet 65.6%: the preheating is lost with the bootstrapped target, and how \
             the dissertation's kept it is open",
        ),
    },
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dissertation::READINGS;

    #[test]
    fn every_reading_is_specs_and_the_reports_others() {
        let others: Vec<&str> = crate::fidelity::READINGS_OF_OPEN_POINTS.iter().map(|r| r.suffix).collect();
        assert_eq!(EVERY_READING[0], "");
        assert_eq!(EVERY_READING[1..], others[..]);
    }

    #[test]
    fn an_entry_speaks_to_its_rows_under_its_readings_only() {
        let force = READINGS
            .iter()
            .find(|r| r.label == "mcv1" && r.at == At::Test("force-0.05") && r.metric == "success_rate")
            .unwrap();
        assert!(CAUSES[0].speaks_to(force, "-raw"));
        assert!(!CAUSES[0].speaks_to(force, ""), "SPEC's seeds split on force-0.05");
        let standard = Reading { at: At::Test("standard"), ..*force };
        assert!(!CAUSES[0].speaks_to(&standard, "-raw"));
        let tempreg = READINGS.iter().find(|r| r.experiment == "final-tempreg").unwrap();
        let gap_2 = CAUSES
            .iter()
            .find(|c| {
                c.experiment == "final-tempreg"
                    && c.label.is_none()
                    && matches!(c.explanation, Explanation::Open(_))
            })
            .unwrap();
        assert!(gap_2.speaks_to(tempreg, "") && gap_2.speaks_to(tempreg, "-raw"));
        assert!(!gap_2.speaks_to(force, ""));
    }
}
