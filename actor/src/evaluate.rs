//! The evaluation loop: whole episodes with a fixed policy, no learning.

use std::ops::Range;

use envs::{Env, EnvSpec, EpisodeSummary, MeanStat, Metrics, derive_seed};

use crate::policy::Policy;

/// Seed stream of the policy, kept apart from the env's.
const POLICY_STREAM: u64 = 1 << 63;

/// The outcome of evaluating a policy.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// Episodes run.
    pub episodes: u64,
    /// Return per episode under the env's own reward structure.
    pub training_reward: MeanStat,
    /// The dissertation's metrics of those episodes.
    pub metrics: Metrics,
}

/// Runs `episodes` episodes of `spec` with policies made by `make_policy`, split over
/// `workers` threads. Episode `k` is seeded from `derive_seed(seed, k)` and recorded in
/// the order of `k`, so the result is the same to the bit whatever the number of workers.
pub fn evaluate<P, F>(spec: &EnvSpec, make_policy: F, episodes: u64, seed: u64, workers: usize) -> Evaluation
where
    P: Policy + Send,
    F: Fn() -> P + Sync,
{
    evaluate_keeping(spec, make_policy, episodes, seed, workers).0
}

/// [`evaluate`], handing back each worker's policy after its episodes, in the order of
/// the episodes they ran, for what they recorded.
pub(crate) fn evaluate_keeping<P, F>(
    spec: &EnvSpec,
    make_policy: F,
    episodes: u64,
    seed: u64,
    workers: usize,
) -> (Evaluation, Vec<P>)
where
    P: Policy + Send,
    F: Fn() -> P + Sync,
{
    let workers = workers.clamp(1, episodes.max(1) as usize) as u64;
    let share = episodes.div_ceil(workers);
    let ranges: Vec<Range<u64>> =
        (0..workers).map(|w| (w * share).min(episodes)..((w + 1) * share).min(episodes)).collect();
    let parts: Vec<(Vec<(f64, EpisodeSummary)>, P)> = std::thread::scope(|scope| {
        let handles: Vec<_> = ranges
            .into_iter()
            .map(|range| {
                scope.spawn(|| {
                    let mut policy = make_policy();
                    (run_episodes(spec, &mut policy, range, seed), policy)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().expect("an evaluation worker panicked")).collect()
    });
    let mut total = Evaluation {
        episodes: 0,
        training_reward: MeanStat::default(),
        metrics: Metrics::for_env(&spec.build(seed)),
    };
    let mut policies = Vec::with_capacity(parts.len());
    for (results, policy) in parts {
        for (training_reward, episode) in results {
            total.episodes += 1;
            total.training_reward.push(training_reward);
            total.metrics.record(&episode);
        }
        policies.push(policy);
    }
    (total, policies)
}

/// The return and summary of each of `episodes`, in order.
fn run_episodes(
    spec: &EnvSpec,
    policy: &mut impl Policy,
    episodes: Range<u64>,
    seed: u64,
) -> Vec<(f64, EpisodeSummary)> {
    let mut env = spec.build(seed);
    let mut observation = vec![0.0; env.observation_len()];
    let mut results = Vec::with_capacity(episodes.clone().count());
    for k in episodes {
        let episode_seed = derive_seed(seed, k);
        env.reseed(episode_seed);
        env.reset();
        policy.begin_episode(derive_seed(episode_seed, POLICY_STREAM));
        let mut total = 0.0;
        loop {
            env.observe(&mut observation);
            let step = env.step(policy.act(&observation));
            total += step.reward;
            if step.done() {
                break;
            }
        }
        results.push((total, env.episode()));
    }
    results
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::UniformRandom;
    use envs::EnvId;

    #[test]
    fn the_split_over_workers_does_not_change_the_result_by_a_bit() {
        for id in [EnvId::MountainCarV2, EnvId::TempRegV40] {
            let spec = EnvSpec::standard(id);
            let actions = spec.build(0).action_count();
            let one = evaluate(&spec, || UniformRandom::new(actions), 30, 5, 1);
            assert_eq!(one.episodes, 30);
            for workers in [2, 3, 7] {
                let split = evaluate(&spec, || UniformRandom::new(actions), 30, 5, workers);
                assert_eq!(split, one, "{id}, {workers} workers");
            }
        }
    }

    #[test]
    fn more_workers_than_episodes_is_fine() {
        let spec = EnvSpec::standard(EnvId::TempRegV41);
        let result = evaluate(&spec, || UniformRandom::new(8), 2, 0, 16);
        assert_eq!(result.episodes, 2);
    }
}
