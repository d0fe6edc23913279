//! MountainCar agrees with Gymnasium bit for bit: `data/gymnasium_mountaincar.json` holds
//! trajectories stepped by Gymnasium's own `MountainCarEnv` (see the script beside it).

use envs::{Env, MountainCar, MountainCarReward, MountainCarScenario};
use serde::Deserialize;

#[derive(Deserialize)]
struct Fixture {
    gymnasium: String,
    cases: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    scenario: String,
    start: [String; 2],
    actions: Vec<usize>,
    steps: Vec<(String, String, bool)>,
}

fn number(repr: &str) -> f64 {
    repr.parse().unwrap_or_else(|_| panic!("fixture number {repr}"))
}

#[test]
fn trajectories_match_gymnasium_bit_for_bit() {
    let fixture: Fixture =
        serde_json::from_str(include_str!("data/gymnasium_mountaincar.json")).expect("fixture parses");
    assert!(fixture.cases.len() >= 40, "fixture of Gymnasium {}", fixture.gymnasium);
    let mut terminated = 0;
    for (index, case) in fixture.cases.iter().enumerate() {
        let scenario = MountainCarScenario::ALL
            .into_iter()
            .find(|s| s.name() == case.scenario)
            .unwrap_or_else(|| panic!("unknown scenario {}", case.scenario));
        let mut env = MountainCar::new(scenario.params(), MountainCarReward::V1, 0);
        env.reset_to(number(&case.start[0]), number(&case.start[1])).unwrap();
        for (t, (&action, (position, velocity, done))) in case.actions.iter().zip(&case.steps).enumerate() {
            let step = env.step(action);
            let expected = (number(position), number(velocity));
            assert_eq!(
                env.state(),
                expected,
                "case {index} ({}), step {t}: {:?} vs Gymnasium {:?}",
                case.scenario,
                env.state(),
                expected
            );
            assert_eq!(step.terminated, *done, "case {index}, step {t}");
            terminated += u32::from(step.terminated);
        }
    }
    assert!(terminated >= 20, "the fixture should reach the goal often, did {terminated} times");
}
