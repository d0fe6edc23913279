//! The actor's side of a run, the same in both modes: step the env copies with the
//! newest weights, send the transitions in batches, and stay within the credit the
//! learner grants, which is how the replay ratio holds across processes.
//!
//! Credit: an actor may have at most [`credit_window`] transitions sent that the
//! learner has not yet taken into replay (the learner's status says how many it took).
//! At a positive replay ratio the learner takes a batch only after making the updates
//! the previous ones were owed, so actors wait for the learner and the ratio of updates
//! to env steps stays as configured; at replay ratio 0 the learner takes everything at
//! once and the window only keeps the shared-memory queue from overflowing.

use std::time::{Duration, Instant};

use actor::{Exploration, LinearSchedule, NStep, TrainingActor};
use envs::{EnvSpec, derive_seed};
use protocol::{ActorStats, Control, Message, TransitionBatch, WeightSnapshot};
use transport::Link;

use crate::config::TrainConfig;

/// Seed streams of restarted actors and of the actors of a resumed run, so neither
/// replays episodes its slot played already.
const RESTART_STREAM: u64 = 1 << 60;
/// How often an actor reports its statistics.
const STATS_INTERVAL: Duration = Duration::from_secs(1);

/// Transitions an actor sends at once.
pub fn flush_size(config: &TrainConfig) -> usize {
    if config.replay_ratio > 0.0 {
        // The learner trains after each batch: sending every step keeps it as close to
        // the single-process order as processes allow.
        config.envs_per_actor
    } else {
        config.envs_per_actor.max(256)
    }
}

/// Transitions an actor may have in flight, not yet taken by the learner.
pub fn credit_window(config: &TrainConfig) -> u64 {
    let flush = flush_size(config) as u64;
    if config.replay_ratio > 0.0 { 8 * flush } else { 16 * flush }
}

/// The actor component driven by messages.
pub struct ActorLoop {
    actor: TrainingActor,
    slot: u32,
    incarnation: u32,
    actors: u32,
    exploration: Exploration,
    schedule: LinearSchedule,
    outgoing: TransitionBatch,
    flush_size: usize,
    window: u64,
    sent: u64,
    consumed: u64,
    learner_env_steps: u64,
    episodes: u64,
    waiting: Duration,
    finished: bool,
    stop: bool,
    last_stats: Instant,
    last_heartbeat: Instant,
    /// When the learner last took transitions of this actor, or when it had none in
    /// flight.
    last_credit: Instant,
}

impl ActorLoop {
    /// Actor `slot` (restarted `incarnation` times) of the run `config` describes,
    /// starting with `weights`. The first actors of a new run play the episodes of the
    /// run's seed; any other actor (restarted, or starting when the learner has env
    /// steps, as in a resumed run) plays those of a stream of its incarnation and the
    /// learner's env steps.
    ///
    /// # Errors
    /// If the weights do not fit the env.
    pub fn new(
        spec: &EnvSpec,
        config: &TrainConfig,
        slot: u32,
        incarnation: u32,
        weights: &WeightSnapshot,
    ) -> anyhow::Result<Self> {
        let seed = match (incarnation, weights.env_steps) {
            (0, 0) => config.seed,
            (k, steps) => derive_seed(derive_seed(config.seed, RESTART_STREAM + u64::from(k)), steps),
        };
        let returns = NStep { n: config.n_step, gamma: config.learner.gamma, time_limit: config.time_limit };
        let actor = TrainingActor::new(spec, slot, config.envs_per_actor, seed, weights, returns)
            .map_err(anyhow::Error::msg)?;
        let mut outgoing = TransitionBatch::new(slot, actor.observation_len());
        outgoing.incarnation = incarnation;
        Ok(Self {
            actor,
            slot,
            incarnation,
            actors: config.slots(),
            exploration: config.exploration,
            schedule: config.epsilon_schedule(),
            outgoing,
            flush_size: flush_size(config),
            window: credit_window(config),
            sent: 0,
            consumed: 0,
            learner_env_steps: 0,
            episodes: 0,
            waiting: Duration::ZERO,
            finished: false,
            stop: false,
            last_stats: Instant::now(),
            last_heartbeat: Instant::now(),
            last_credit: Instant::now(),
        })
    }

    /// Handles everything waiting on the link.
    ///
    /// # Errors
    /// If the link fails or a weight snapshot does not fit.
    pub fn drain(&mut self, link: &mut dyn Link) -> anyhow::Result<()> {
        while let Some(message) = link.receive()? {
            match message {
                Message::Weights(weights) if weights.version > self.actor.weights_version() => {
                    self.actor.load(&weights).map_err(anyhow::Error::msg)?;
                }
                Message::Status(status) => {
                    self.learner_env_steps = status.env_steps;
                    self.finished |= status.finished;
                    if let Some(credit) = status.consumed.get(self.slot as usize)
                        && credit.incarnation == self.incarnation
                        && credit.transitions > self.consumed
                    {
                        self.consumed = credit.transitions;
                        self.last_credit = Instant::now();
                    }
                }
                Message::Control(Control::Stop) => self.stop = true,
                Message::Control(Control::Heartbeat) => self.last_heartbeat = Instant::now(),
                Message::Weights(_) | Message::Transitions(_) | Message::Stats(_) => {}
            }
        }
        Ok(())
    }

    /// True when training is over or the launcher said stop.
    pub fn over(&self) -> bool {
        self.finished || self.stop
    }

    /// True if one more step of every copy stays within the credit.
    pub fn may_step(&self) -> bool {
        let in_flight = self.sent + self.outgoing.len() as u64 - self.consumed;
        !self.over() && in_flight + self.actor.copies() as u64 <= self.window
    }

    /// Steps every env copy once, keeping the transitions for the next send.
    pub fn step(&mut self) {
        let epsilon =
            self.exploration.epsilon(&self.schedule, self.slot, self.actors, self.learner_env_steps);
        let before = self.outgoing.finished_episodes.len();
        self.actor.step(epsilon, &mut self.outgoing);
        self.episodes += (self.outgoing.finished_episodes.len() - before) as u64;
    }

    /// True when enough transitions wait to be sent.
    pub fn batch_full(&self) -> bool {
        self.outgoing.len() >= self.flush_size
    }

    /// Sends the transitions kept so far, if any.
    ///
    /// # Errors
    /// If the link fails.
    pub fn flush(&mut self, link: &mut dyn Link) -> anyhow::Result<()> {
        if self.outgoing.is_empty() {
            return Ok(());
        }
        self.outgoing.actor_env_steps = self.actor.env_steps();
        self.outgoing.weights_version = self.actor.weights_version();
        // The batch travels inside the message and comes back, keeping its buffers.
        let message = Message::Transitions(std::mem::take(&mut self.outgoing));
        let sent = link.send(&message);
        let Message::Transitions(batch) = message else { unreachable!("built as transitions above") };
        self.outgoing = batch;
        sent?;
        if self.sent == self.consumed {
            // Nothing was owed until now: the wait for credit starts here.
            self.last_credit = Instant::now();
        }
        self.sent += self.outgoing.len() as u64;
        self.outgoing.clear();
        Ok(())
    }

    /// Sends statistics if a report is due.
    ///
    /// # Errors
    /// If the link fails.
    pub fn report(&mut self, link: &mut dyn Link) -> anyhow::Result<()> {
        if self.last_stats.elapsed() < STATS_INTERVAL {
            return Ok(());
        }
        link.send(&Message::Stats(ActorStats {
            actor: self.slot,
            incarnation: self.incarnation,
            env_steps: self.actor.env_steps(),
            episodes: self.episodes,
            weights_version: self.actor.weights_version(),
            waiting_seconds: self.waiting.as_secs_f64(),
        }))?;
        self.last_stats = Instant::now();
        Ok(())
    }

    /// Waits for credit (or anything else) for at most `timeout`.
    ///
    /// # Errors
    /// If the link fails.
    pub fn wait(&mut self, link: &mut dyn Link, timeout: Duration) -> anyhow::Result<()> {
        let started = Instant::now();
        link.wait(timeout)?;
        self.waiting += started.elapsed();
        Ok(())
    }

    /// Time since the launcher's last heartbeat (or since the start).
    pub fn since_heartbeat(&self) -> Duration {
        self.last_heartbeat.elapsed()
    }

    /// How long the learner has taken none of the transitions this actor has in flight
    /// (zero with none in flight).
    pub fn since_credit(&self) -> Duration {
        if self.sent > self.consumed { self.last_credit.elapsed() } else { Duration::ZERO }
    }
}

#[cfg(test)]
mod tests {
    use protocol::{ActorCredit, LearnerStatus};
    use transport::Role;
    use transport::local::LocalHub;

    use super::*;
    use crate::config::tests::small_config;

    /// With 3-step returns an actor sends nothing for its first two steps, then one
    /// transition a step; at the end of a MountainCar episode (truncated at 200 steps by
    /// a policy that never reaches the goal) the last two, shorter, follow at once.
    #[test]
    fn an_n_step_actor_sends_whole_windows_and_flushes_them_at_episode_ends() {
        let mut config = small_config(1);
        config.n_step = 3;
        config.eps_start = 0.0;
        config.eps_min = 0.0;
        let spec = config.validate().unwrap();
        let layout = config.network_layout(&spec);
        // All-zero weights: every Q-value is 0, so the greedy action is always 0 (push
        // left), which never reaches the goal.
        let parameters = vec![0.0; layout.parameter_count()];
        let weights = WeightSnapshot { version: 0, learner_updates: 0, env_steps: 0, parameters, layout };
        let hub = LocalHub::new(1);
        let (mut link, mut learner) = (hub.link(Role::Actor(0)), hub.link(Role::Learner));
        let mut actor = ActorLoop::new(&spec, &config, 0, 0, &weights).unwrap();
        let mut steps = Vec::new();
        for _ in 0..250 {
            // Credit for everything sent, so the window never stops the actor.
            let taken = ActorCredit { incarnation: 0, transitions: actor.sent };
            learner
                .send(&Message::Status(LearnerStatus { consumed: vec![taken], ..LearnerStatus::default() }))
                .unwrap();
            actor.drain(&mut link).unwrap();
            assert!(actor.may_step());
            actor.step();
            actor.flush(&mut link).unwrap();
        }
        while let Some(message) = learner.receive().unwrap() {
            if let Message::Transitions(batch) = message {
                assert!(!batch.terminated.iter().any(|&t| t), "a truncated episode bootstraps");
                steps.extend(batch.steps);
            }
        }
        let mut expected = vec![3u8; 198];
        expected.extend([2, 1]);
        expected.extend([3; 48]);
        assert_eq!(steps, expected);
    }

    #[test]
    fn an_actor_stops_at_its_credit_and_goes_on_when_the_learner_takes() {
        let config = small_config(1);
        let spec = config.validate().unwrap();
        let layout = config.network_layout(&spec);
        let weights = WeightSnapshot {
            version: 0,
            learner_updates: 0,
            env_steps: 0,
            parameters: vec![0.0; layout.parameter_count()],
            layout,
        };
        let hub = LocalHub::new(1);
        let (mut link, mut learner) = (hub.link(Role::Actor(0)), hub.link(Role::Learner));
        let mut actor = ActorLoop::new(&spec, &config, 0, 0, &weights).unwrap();
        let mut steps = 0;
        while actor.may_step() {
            actor.step();
            actor.flush(&mut link).unwrap();
            steps += 1;
        }
        assert_eq!(steps, credit_window(&config));

        let credit = |incarnation, transitions| LearnerStatus {
            consumed: vec![ActorCredit { incarnation, transitions }],
            ..LearnerStatus::default()
        };
        // Credit for another incarnation of the slot is not this actor's.
        learner.send(&Message::Status(credit(1, 5))).unwrap();
        actor.drain(&mut link).unwrap();
        assert!(!actor.may_step());
        learner.send(&Message::Status(credit(0, 5))).unwrap();
        actor.drain(&mut link).unwrap();
        assert!(actor.may_step());
        learner.send(&Message::Status(LearnerStatus { finished: true, ..credit(0, 8) })).unwrap();
        actor.drain(&mut link).unwrap();
        assert!(actor.over() && !actor.may_step());
    }
}
