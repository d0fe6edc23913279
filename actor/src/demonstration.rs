//! Demonstrations: a teacher's action on every observation of whole episodes, for a
//! network to imitate (`learner::Imitation`). The teacher acts itself, or a pupil acts
//! while the teacher is asked what it would have done: DAgger's data (Ross, Gordon and
//! Bagnell, 2011), the states the pupil's own mistakes lead to, labelled by the teacher.

use envs::EnvSpec;

use crate::evaluate::{Evaluation, evaluate_keeping};
use crate::policy::Policy;

/// The teacher's actions on the observations of some episodes, in the order of the
/// episodes and of their steps.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Demonstrations {
    /// The observations, laid end to end.
    pub observations: Vec<f32>,
    /// The teacher's action on each.
    pub actions: Vec<usize>,
    /// The teacher's value of every action on each, laid end to end, for a teacher that
    /// chooses by values ([`Policy::action_values`]); empty for one that follows a rule.
    pub values: Vec<f32>,
}

impl Demonstrations {
    /// Observations held.
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// Whether none are held.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// Adds `other`'s after these.
    pub fn extend(&mut self, other: Self) {
        self.observations.extend(other.observations);
        self.actions.extend(other.actions);
        self.values.extend(other.values);
    }

    /// Drops the oldest until at most `n` are held, as a replay memory of `n` keeps only
    /// the latest transitions.
    pub fn keep_latest(&mut self, n: usize) {
        let dropped = self.len().saturating_sub(n);
        if dropped == 0 {
            return;
        }
        let (inputs, values) = (self.observations.len() / self.len(), self.values.len() / self.len());
        self.observations.drain(..dropped * inputs);
        self.values.drain(..dropped * values);
        self.actions.drain(..dropped);
    }
}

/// Runs `episodes` episodes of `spec` as [`crate::evaluate`] does, acted by
/// `make_pupil`'s policies if given, else by the teacher's, and records the teacher's
/// action, and its action values if it has them, on every observation. The same seeds
/// give the same episodes whatever `workers`.
pub fn demonstrate<T, P>(
    spec: &EnvSpec,
    make_teacher: impl Fn() -> T + Sync,
    make_pupil: Option<&(dyn Fn() -> P + Sync)>,
    episodes: u64,
    seed: u64,
    workers: usize,
) -> (Evaluation, Demonstrations)
where
    T: Policy + Send,
    P: Policy + Send,
{
    let make = || Demonstrated {
        teacher: make_teacher(),
        pupil: make_pupil.map(|make| make()),
        recorded: Demonstrations::default(),
    };
    let (evaluation, policies) = evaluate_keeping(spec, make, episodes, seed, workers);
    let mut all = Demonstrations::default();
    for policy in policies {
        all.extend(policy.recorded);
    }
    (evaluation, all)
}

/// Acts as its pupil (or its teacher, without one) and records the teacher's choices.
struct Demonstrated<T, P> {
    teacher: T,
    pupil: Option<P>,
    recorded: Demonstrations,
}

impl<T: Policy, P: Policy> Policy for Demonstrated<T, P> {
    fn begin_episode(&mut self, seed: u64) {
        self.teacher.begin_episode(seed);
        if let Some(pupil) = &mut self.pupil {
            pupil.begin_episode(seed);
        }
    }

    fn act(&mut self, observation: &[f32]) -> usize {
        // The teacher sees every observation in turn, as when it acts: a planner's plan
        // runs on from its last one.
        let taught = self.teacher.act(observation);
        self.recorded.observations.extend_from_slice(observation);
        self.recorded.actions.push(taught);
        if let Some(values) = self.teacher.action_values() {
            // The network's outputs are f32; so are the values it is fitted to.
            #[expect(clippy::cast_possible_truncation)]
            self.recorded.values.extend(values.iter().map(|&v| v as f32));
        }
        self.pupil.as_mut().map_or(taught, |pupil| pupil.act(observation))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::{Thermostat, UniformRandom};
    use envs::{EnvId, EnvSpec};

    /// Acted by the teacher, the episodes are the teacher's evaluation and every action
    /// recorded is the one taken; acted by a pupil, they are the pupil's, the labels the
    /// teacher's on the pupil's observations; and the workers do not change either.
    #[test]
    fn the_teacher_labels_the_episodes_whoever_acts() {
        let spec = EnvSpec::standard(EnvId::TempRegV41);
        let teacher = || Thermostat { preheat: true };
        let (acted, taught) =
            demonstrate(&spec, teacher, None::<&(dyn Fn() -> UniformRandom + Sync)>, 6, 2, 1);
        assert_eq!(acted, crate::evaluate(&spec, teacher, 6, 2, 1));
        let steps = 6 * 288;
        assert_eq!(
            (taught.len(), taught.observations.len()),
            (steps, steps * envs::tempreg::OBSERVATION_LEN)
        );
        let mut replay = Thermostat { preheat: true };
        let replayed: Vec<usize> =
            taught.observations.chunks_exact(envs::tempreg::OBSERVATION_LEN).map(|o| replay.act(o)).collect();
        assert_eq!(replayed, taught.actions, "the thermostat's labels are its actions");
        assert!(taught.values.is_empty(), "a thermostat follows a rule, it has no values");

        let pupil: &(dyn Fn() -> UniformRandom + Sync) = &|| UniformRandom::new(envs::tempreg::ACTIONS);
        let (pupil_acted, labelled) = demonstrate(&spec, teacher, Some(pupil), 6, 2, 1);
        assert_eq!(pupil_acted, crate::evaluate(&spec, pupil, 6, 2, 1));
        assert_ne!(labelled.observations, taught.observations, "the pupil's episodes go elsewhere");
        let relabelled: Vec<usize> = labelled
            .observations
            .chunks_exact(envs::tempreg::OBSERVATION_LEN)
            .map(|o| replay.act(o))
            .collect();
        assert_eq!(relabelled, labelled.actions);
        assert_eq!(demonstrate(&spec, teacher, Some(pupil), 6, 2, 3), (pupil_acted, labelled));
    }

    /// Keeping the latest n keeps the last n observations with their actions and values,
    /// and keeping more than are held keeps them all.
    #[test]
    fn keeping_the_latest_drops_the_oldest_whole() {
        let held = Demonstrations {
            observations: vec![0.0, 0.5, 1.0, 1.5, 2.0, 2.5],
            actions: vec![0, 1, 2],
            values: vec![0.0, -1.0, 1.0, -2.0, 2.0, -3.0],
        };
        let mut kept = held.clone();
        kept.keep_latest(3);
        assert_eq!(kept, held);
        kept.keep_latest(2);
        let latest = Demonstrations {
            observations: vec![1.0, 1.5, 2.0, 2.5],
            actions: vec![1, 2],
            values: vec![1.0, -2.0, 2.0, -3.0],
        };
        assert_eq!(kept, latest);
        kept.keep_latest(0);
        assert!(kept.is_empty() && kept.observations.is_empty() && kept.values.is_empty());
    }

    /// A teacher that chooses by values hands over all of them, and its action is the
    /// best by them.
    #[test]
    fn the_planner_labels_every_action_with_its_value() {
        let spec = EnvSpec::standard(EnvId::TempRegV41);
        let teacher = || crate::Planner::for_spec(&spec, 0.99).unwrap();
        let (_, taught) = demonstrate(&spec, teacher, None::<&(dyn Fn() -> UniformRandom + Sync)>, 2, 5, 2);
        let actions = envs::tempreg::ACTIONS;
        assert_eq!(taught.values.len(), taught.len() * actions);
        for (values, &action) in taught.values.chunks_exact(actions).zip(&taught.actions) {
            let best = values.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            assert_eq!(values[action], best, "{values:?}: the planner took {action}");
        }
        let spread = |v: &[f32]| {
            v.iter().copied().fold(f32::NEG_INFINITY, f32::max)
                - v.iter().copied().fold(f32::INFINITY, f32::min)
        };
        assert!(
            taught.values.chunks_exact(actions).any(|v| spread(v) > 1.0),
            "the values tell actions apart"
        );
    }
}
