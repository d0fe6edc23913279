//! Cross-crate checks of the envs through the actor's policies and evaluation loop.

use actor::{EnergyPump, Policy, evaluate};
use envs::{Env, EnvId, EnvSpec, EpisodeSummary, MetricsReport, MountainCarScenario};

/// The energy pump is MountainCar's sanity baseline: from every standard start it must
/// reach the goal within the 200-step limit.
#[test]
fn energy_pump_reaches_the_goal_from_every_standard_start() {
    let spec = EnvSpec::standard(EnvId::MountainCarV1);
    let params = MountainCarScenario::Standard.params();
    let starts = 2001;
    let mut worst = 0;
    for k in 0..starts {
        let start =
            params.start_low + (params.start_high - params.start_low) * k as f64 / (starts - 1) as f64;
        let envs::AnyEnv::MountainCar(mut car) = spec.build(0) else { unreachable!() };
        car.reset_to(start, 0.0).unwrap();
        let mut obs = [0.0f32; 2];
        let mut pump = EnergyPump;
        loop {
            car.observe(&mut obs);
            if car.step(pump.act(&obs)).done() {
                break;
            }
        }
        let episode = car.episode();
        assert!(episode.reached_goal, "no goal from {start} in {} steps", episode.steps);
        worst = worst.max(episode.steps);
    }
    assert!(worst < 200, "worst case {worst} steps");
}

#[test]
fn energy_pump_evaluation_succeeds_on_every_episode() {
    let result = evaluate(&EnvSpec::standard(EnvId::MountainCarV2), || EnergyPump, 1000, 3, 2);
    let MetricsReport::MountainCar(report) = result.metrics.report() else { panic!("MountainCar report") };
    assert_eq!(report.success_rate, Some(1.0));
    assert!(report.buckets.iter().all(|b| b.success_rate == Some(1.0) && b.episodes > 150));
}

/// The env's episode summary agrees with a recount made from the observations alone: the
/// control score against the target in force when the action was taken, and its other
/// reading against the target the next observation shows, which differ on switch steps.
#[test]
fn temperature_metrics_agree_with_a_recount_from_observations() {
    let mut differ_on_switches = 0;
    for scenario in ["standard", "switch-12", "fast-small", "hot"] {
        let spec = EnvSpec::new(EnvId::TempRegV40, scenario).unwrap();
        let mut env = spec.build(17);
        let mut obs = [0.0; 9];
        let (mut in_target, mut in_shown_target, mut switches, mut preheated, mut heater) = (0, 0, 0, 0, 0);
        let mut t = 0usize;
        loop {
            env.observe_exact(&mut obs);
            let (target, countdown) = (obs[3], obs[5]);
            // A crude thermostat, so the counts are not all zero.
            let action = if obs[0] < target { 4 } else { 2 } | usize::from(t.is_multiple_of(3));
            heater += usize::from(action & 4 != 0);
            let step = env.step(action);
            env.observe_exact(&mut obs);
            in_target += usize::from((obs[0] - target).abs() <= 0.5);
            in_shown_target += usize::from((obs[0] - obs[3]).abs() <= 0.5);
            if countdown == 1.0 {
                switches += 1;
                preheated += usize::from((obs[0] - obs[3]).abs() <= 0.5);
            }
            t += 1;
            if step.done() {
                break;
            }
        }
        let EpisodeSummary::TempReg(e) = env.episode() else { panic!("temperature summary") };
        assert_eq!(e.steps as usize, t, "{scenario}");
        assert_eq!(
            (
                e.in_target_steps as usize,
                e.in_shown_target_steps as usize,
                e.switches as usize,
                e.preheated_switches as usize,
                e.heater_steps as usize
            ),
            (in_target, in_shown_target, switches, preheated, heater),
            "{scenario}"
        );
        assert!(in_target > 0, "{scenario}: the thermostat should hold the target sometimes");
        differ_on_switches += usize::from(in_target != in_shown_target);
    }
    assert!(differ_on_switches > 0, "the two control readings never differed");
}

/// The temperature task's reference controllers hold what they are built for: the
/// thermostat keeps the band on most steps and the preheating one also meets most switches
/// (docs/results: with the dissertation's published scores, under each reward).
#[test]
fn the_thermostats_hold_the_band_and_the_preheating_one_meets_the_switches() {
    use actor::Thermostat;
    let spec = EnvSpec::standard(EnvId::TempRegV41);
    let report = |preheat| {
        let result = evaluate(&spec, || Thermostat { preheat }, 200, 0, 2);
        let MetricsReport::TempReg(report) = result.metrics.report() else { panic!("temperature report") };
        (report.control_score.unwrap(), report.preheat_score.unwrap(), result.training_reward.mean().unwrap())
    };
    let (hold, hold_preheat, hold_return) = report(false);
    let (control, preheat, preheat_return) = report(true);
    assert!(hold > 0.6 && hold_preheat < 0.1, "thermostat: control {hold}, preheat {hold_preheat}");
    assert!(control > 0.5 && preheat > 0.5, "preheating thermostat: control {control}, preheat {preheat}");
    // V4.1 pays for preheating: the preheating controller earns more.
    assert!(preheat_return > hold_return, "{preheat_return} against {hold_return}");
}

/// The planner earns more of each reward than both thermostats, as a policy that plans
/// the reward it is paid must; under V4.1 it meets the +20's band (1° of the next target)
/// at most switches but lands within 0.5° of it at few, since the reward asks for no more
/// (docs/results: what SPEC's rewards ask for); without the +20 (V4.2) it does not preheat.
#[test]
fn the_planner_earns_more_of_each_reward_than_the_thermostats() {
    use actor::{Planner, Thermostat};
    for id in [EnvId::TempRegV40, EnvId::TempRegV41, EnvId::TempRegV42] {
        let spec = EnvSpec::standard(id);
        let report = |result: actor::Evaluation| {
            let MetricsReport::TempReg(report) = result.metrics.report() else {
                panic!("temperature report")
            };
            (result.training_reward.mean().unwrap(), report)
        };
        let planner = Planner::for_spec(&spec, runtime::GAMMA).unwrap();
        let (planned, metrics) = report(evaluate(&spec, || planner.clone(), 40, 0, 2));
        for preheat in [false, true] {
            let (thermostat, _) = report(evaluate(&spec, || Thermostat { preheat }, 40, 0, 2));
            assert!(
                planned > thermostat,
                "{id}: planner {planned}, thermostat (preheat {preheat}) {thermostat}"
            );
        }
        let (near, within_1deg) = (metrics.preheat_score.unwrap(), metrics.preheat_score_1deg.unwrap());
        match id {
            EnvId::TempRegV41 => assert!(within_1deg > 0.8 && near < 0.2, "{id}: {within_1deg}, {near}"),
            EnvId::TempRegV42 => assert!(within_1deg < 0.2 && near < 0.1, "{id}: {within_1deg}, {near}"),
            _ => assert!(within_1deg > 0.8, "{id}: {within_1deg}"),
        }
    }
    let mountaincar = EnvSpec::standard(EnvId::MountainCarV1);
    assert!(Planner::for_spec(&mountaincar, runtime::GAMMA).is_none());
}
