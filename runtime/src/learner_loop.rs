//! The learner's side of a run, the same in both modes: take transitions from a
//! [`Link`], make the updates they are owed, publish weights and status, validate on
//! schedule, and keep the run directory's log, checkpoint and summary.

use std::collections::VecDeque;
use std::fs::File;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use actor::{Evaluation, QFunction, evaluate};
use anyhow::Context;
use envs::{EnvSpec, MetricsReport, derive_seed};
use learner::{Backend, Learner, LearnerState, QNetwork};
use protocol::{ActorCredit, ActorStats, Control, LearnerStatus, Message, TransitionBatch, WeightSnapshot};
use serde::{Deserialize, Serialize};
use transport::{Link, Rejected};

use scalars::ScalarLog;

use crate::config::TrainConfig;
use crate::remote::NetworkSummary;
use crate::run_dir::{RunDir, Sealed, check_made_with, load_snapshot, mean_weights, read_sealed};

/// Seed streams of the run's components, apart from the actors' (0, 1, ...).
const LEARNER_STREAM: u64 = 1 << 62;
pub(crate) const VALIDATION_STREAM: u64 = 1 << 61;
/// The longest the status goes unpublished, so the launcher's progress stays live.
const STATUS_INTERVAL: Duration = Duration::from_millis(100);
/// The longest one [`LearnerLoop::pump`] goes on while batches keep coming, so the
/// process around it still looks at signals and heartbeats.
const PUMP_BUDGET: Duration = Duration::from_millis(50);

/// One line of `validation.csv`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ValidationRow {
    /// Training episodes finished when the validation ran.
    pub episode: u64,
    /// Env steps the learner had received.
    pub env_steps: u64,
    /// Gradient steps made.
    pub updates: u64,
    /// Exploration rate at that point (the mean over actors for Ape-X exploration).
    pub epsilon: f64,
    /// Seconds since the start of training.
    pub wall_seconds: f64,
    /// Mean greedy return under the training reward.
    pub mean_reward: f64,
    /// Its standard error.
    pub mean_reward_stderr: Option<f64>,
    /// MountainCar: mean MCV1 score (minus the steps).
    pub mcv1_score: Option<f64>,
    /// MountainCar: share of episodes that reached the goal.
    pub success_rate: Option<f64>,
    /// Temperature: control score.
    pub control_score: Option<f64>,
    /// Temperature: preheating score.
    pub preheat_score: Option<f64>,
}

/// What the learner heard from one actor slot; part of `summary.json`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ActorSummary {
    /// Incarnations of the slot that sent transitions.
    pub incarnations: u32,
    /// Transitions taken into replay.
    pub transitions: u64,
    /// Batches taken.
    pub batches: u64,
    /// Batches whose sequence number was not the next one expected.
    pub sequence_gaps: u64,
    /// Newest weight version the slot acted with.
    pub newest_weights_version: u64,
    /// The slot's newest statistics message.
    pub last_stats: Option<ActorStatsSummary>,
}

/// The parts of [`ActorStats`] worth keeping.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ActorStatsSummary {
    /// Env steps of the reporting incarnation.
    pub env_steps: u64,
    /// Episodes it finished.
    pub episodes: u64,
    /// Seconds it waited for credit.
    pub waiting_seconds: f64,
}

/// `summary.json`: the learner's account of the run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Training episodes finished.
    pub episodes: u64,
    /// Env steps received.
    pub env_steps: u64,
    /// Gradient steps made.
    pub updates: u64,
    /// Weight snapshots published.
    pub weights_published: u64,
    /// Seconds from the learner's start to the end of training.
    pub wall_seconds: f64,
    /// Per actor slot.
    pub actors: Vec<ActorSummary>,
    /// Bytes dropped by the transport because they were not a message, by reason.
    pub rejected_messages: std::collections::BTreeMap<String, u64>,
    /// Decoded batches refused because they did not fit the run, with the newest reason.
    pub refused_batches: u64,
    /// Why the newest batch was refused.
    pub last_refusal: Option<String>,
    /// The newest validation.
    pub last_validation: Option<ValidationRow>,
}

/// `summary.json`: the [`RunSummary`] and what is not carried over a resume.
#[derive(Serialize)]
struct SummaryFile<'a> {
    #[serde(flatten)]
    summary: &'a RunSummary,
    /// CPU seconds of the process that wrote it, all its threads, since it started: the
    /// learner's process, or the whole run in `--single-process`; over its
    /// `wall_seconds` (a run not resumed), the share of a core it had.
    process_cpu_seconds: Option<f64>,
    /// Seconds this process spent in gradient steps (the minibatch, the passes, Adam,
    /// the priorities) since it started: in a run not resumed, the rest of
    /// `wall_seconds`, per update, is what the run costs the learner besides its updates
    /// (messaging and waiting; in `--single-process` also the actors' turns).
    update_seconds: f64,
    /// Per actor slot: the host it ran on (the learner's for local slots, the joining
    /// host's for remote ones; empty for a remote slot nobody took).
    actor_hosts: &'a [String],
    /// What the gateway to remote actors did, if the run listened.
    #[serde(skip_serializing_if = "Option::is_none")]
    network: Option<&'a NetworkSummary>,
}

/// `checkpoint.bin`: the learner loop's whole state, so `--resume` goes on where it
/// stopped. The actors are not in it: those of a resumed run start new episodes, and
/// the episodes that were under way are lost.
#[derive(Serialize, Deserialize)]
struct Checkpoint {
    /// The TOML of the config it was made with: first, so `--resume` compares it with the
    /// run's `config.toml` before anything else is read (run_dir.rs's `check_made_with`).
    config: String,
    learner: LearnerState,
    progress: LoopState,
}

/// The loop's own part of a checkpoint.
#[derive(Serialize, Deserialize)]
struct LoopState {
    weights_version: u64,
    episodes: u64,
    owed_updates: f64,
    next_validation: u64,
    validations: Vec<ValidationRow>,
    summary: RunSummary,
    wall_seconds: f64,
    /// Scalars in the run's scalar log when the checkpoint was taken.
    scalars: u64,
    /// The best validation return so far, the one `best.bin` holds the network of.
    best_reward: Option<f64>,
}

/// How a learner loop begins.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Start {
    /// A new run: fresh networks, an empty memory.
    Fresh,
    /// From the run directory's checkpoint.
    Resume,
}

/// Whether validation episodes run in the loop's thread or beside it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ValidationMode {
    /// In the loop, with all cores: training waits, and a seed fixes the whole run.
    Inline,
    /// In a thread of its own, so training goes on meanwhile.
    Background,
}

/// The state of a validation that was started.
struct Pending {
    row: ValidationRow,
    result: mpsc::Receiver<Evaluation>,
    /// The validated network's parameters, kept as `best.bin` if it validates best.
    parameters: Vec<f32>,
}

/// What one [`LearnerLoop::pump`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Pumped {
    /// Something was received or trained; false means the learner may sleep.
    pub worked: bool,
    /// The launcher asked to stop.
    pub stop: bool,
}

/// The learner component driven by messages.
pub struct LearnerLoop {
    spec: EnvSpec,
    config: TrainConfig,
    run: RunDir,
    learner: Learner,
    mode: ValidationMode,
    /// Threads of an inline validation.
    validation_threads: usize,
    version: u64,
    episodes: u64,
    owed_updates: f64,
    credit: Vec<ActorCredit>,
    /// Slots whose current incarnation sent a batch since this loop began.
    heard: Vec<bool>,
    expected_sequence: Vec<u64>,
    inbox: Vec<VecDeque<TransitionBatch>>,
    turn: usize,
    /// Per slot: the host it runs on, for `summary.json`.
    hosts: Vec<String>,
    /// What the gateway to remote actors did, for `summary.json`.
    network: Option<NetworkSummary>,
    summary: RunSummary,
    next_validation: u64,
    pending: Option<Pending>,
    log: csv::Writer<File>,
    validations: Vec<ValidationRow>,
    started: Instant,
    /// Training seconds before this loop began (those of the runs it resumes).
    earlier_seconds: f64,
    last_status: Instant,
    last_heartbeat: Instant,
    inputs: usize,
    actions: usize,
    scalars: ScalarLog,
    window: ScalarWindow,
    /// The best validation return so far (`best.bin`'s).
    best_reward: Option<f64>,
    /// Per slot: weight versions its newest batch was behind, and its newest wait.
    weights_lag: Vec<u64>,
    waiting_seconds: Vec<f64>,
    /// Time in gradient steps since this loop began (`summary.json`'s `update_seconds`).
    update_time: Duration,
    /// The newest weights published, always a [`Message::Weights`]: refreshed in place,
    /// so publishing every update allocates nothing.
    weights: Message,
}

/// Updates between two rows of rates and means in the scalar log.
const SCALARS_EVERY: u64 = 1000;

/// What the scalar log's rates and means are taken over: the updates since its last row.
struct ScalarWindow {
    since: Instant,
    env_steps: u64,
    updates: u64,
    loss: f64,
    q_taken: f64,
}

impl ScalarWindow {
    fn new(env_steps: u64, updates: u64) -> Self {
        Self { since: Instant::now(), env_steps, updates, loss: 0.0, q_taken: 0.0 }
    }
}

impl LearnerLoop {
    /// A learner for `config`, logging into `run`: a new one, or the one `run`'s
    /// checkpoint holds.
    ///
    /// # Errors
    /// If the log cannot be written, or the checkpoint is missing, damaged or of
    /// another config.
    pub fn new(
        spec: &EnvSpec,
        config: &TrainConfig,
        run: &RunDir,
        mode: ValidationMode,
        start: Start,
    ) -> anyhow::Result<Self> {
        let layout = config.network_layout(spec);
        let slots = config.slots() as usize;
        let (learner, saved) = match start {
            Start::Fresh => {
                let learner =
                    Learner::new(config.learner.clone(), &layout, derive_seed(config.seed, LEARNER_STREAM));
                let progress = LoopState {
                    weights_version: 0,
                    episodes: 0,
                    owed_updates: 0.0,
                    next_validation: config.validation_interval,
                    validations: Vec::new(),
                    summary: RunSummary {
                        actors: vec![ActorSummary::default(); slots],
                        ..RunSummary::default()
                    },
                    wall_seconds: 0.0,
                    scalars: 0,
                    best_reward: None,
                };
                (learner, progress)
            }
            Start::Resume => {
                let path = run.path().join(RunDir::CHECKPOINT);
                let payload = read_sealed(&path, Sealed::Checkpoint)?;
                check_made_with(&path, &payload, config)?;
                let Checkpoint { learner, progress, .. } = postcard::from_bytes(&payload)
                    .with_context(|| format!("{} does not hold a learner's state", path.display()))?;
                let misfit = |e: &dyn std::fmt::Display| {
                    anyhow::anyhow!("{} does not fit the run's config: {e}", path.display())
                };
                if progress.summary.actors.len() != slots {
                    let actors = progress.summary.actors.len();
                    return Err(misfit(&format!("it is of {actors} actors, the config has {slots}")));
                }
                (
                    Learner::restore(config.learner.clone(), &layout, learner).map_err(|e| misfit(&e))?,
                    progress,
                )
            }
        };
        let scalars = match start {
            Start::Fresh => ScalarLog::create(run.path())?,
            Start::Resume => ScalarLog::reopen(run.path(), saved.scalars)?,
        };
        let window = ScalarWindow::new(learner.env_steps(), learner.updates());
        Ok(Self {
            best_reward: saved.best_reward,
            scalars,
            window,
            weights_lag: vec![0; slots],
            waiting_seconds: vec![0.0; slots],
            update_time: Duration::ZERO,
            weights: Message::Weights(learner.snapshot(saved.weights_version)),
            spec: *spec,
            config: config.clone(),
            run: run.clone(),
            learner,
            mode,
            validation_threads: std::thread::available_parallelism().map_or(1, usize::from),
            version: saved.weights_version,
            episodes: saved.episodes,
            owed_updates: saved.owed_updates,
            credit: vec![ActorCredit::default(); slots],
            heard: vec![false; slots],
            expected_sequence: vec![0; slots],
            inbox: vec![VecDeque::new(); slots],
            turn: 0,
            hosts: {
                // Local slots run here; remote ones are named when the gateway gives them out.
                let mut hosts = vec![crate::remote::host_name(); config.actors as usize];
                hosts.resize(slots, String::new());
                hosts
            },
            network: None,
            summary: saved.summary,
            next_validation: saved.next_validation,
            pending: None,
            log: run.validation_log(&saved.validations)?,
            validations: saved.validations,
            started: Instant::now(),
            earlier_seconds: saved.wall_seconds,
            last_status: Instant::now(),
            last_heartbeat: Instant::now(),
            inputs: layout.inputs,
            actions: layout.actions,
        })
    }

    /// Runs inline validations with `threads` threads instead of one per core (the
    /// result is the same: each validation episode has its own seed).
    pub fn with_validation_threads(mut self, threads: usize) -> Self {
        self.validation_threads = threads.max(1);
        self
    }

    /// Publishes the initial weights and status, which actors wait for, and starts a
    /// validation a resumed run is due (the one its checkpoint was taken for).
    ///
    /// # Errors
    /// If the link fails or the validation's checkpoint cannot be written.
    pub fn announce(&mut self, link: &mut dyn Link) -> anyhow::Result<()> {
        self.publish_weights(link)?;
        self.validate_if_due()?;
        self.publish_status(link, false)
    }

    /// The initial weights, for actors built beside the learner.
    pub fn snapshot(&self) -> WeightSnapshot {
        self.learner.snapshot(self.version)
    }

    /// Seconds of training so far, across resumes.
    fn wall_seconds(&self) -> f64 {
        self.earlier_seconds + self.started.elapsed().as_secs_f64()
    }

    /// Training episodes finished.
    pub fn episodes(&self) -> u64 {
        self.episodes
    }

    /// The error a run ends with when [`LearnerLoop::pump`] failed with `error`: where it
    /// stopped, why, and the checkpoint to go on from, which predates the fault (a
    /// checkpoint is written only between updates, and a failed write leaves the old one).
    pub fn stopped(&self, error: &anyhow::Error) -> anyhow::Error {
        anyhow::anyhow!(
            "training stopped at episode {}: {error:#}; {}",
            self.episodes,
            self.run.resume_hint()
        )
    }

    /// Notes, for the summary, the hosts that remote slots were given to (`(slot, host)`)
    /// and what the gateway to them did.
    pub fn note_network(&mut self, hosts: &[(u32, String)], network: NetworkSummary) {
        for (slot, host) in hosts {
            if let Some(entry) = self.hosts.get_mut(*slot as usize) {
                entry.clone_from(host);
            }
        }
        self.network = Some(network);
    }

    /// True once the episode budget is spent.
    pub fn done(&self) -> bool {
        self.episodes >= self.config.episodes
    }

    /// Time since the launcher's last heartbeat (or since the start).
    pub fn since_heartbeat(&self) -> Duration {
        self.last_heartbeat.elapsed()
    }

    /// Takes every message waiting, training after each transition batch the updates
    /// it is owed, and validates when due. Batches are taken from the actors in turn, so
    /// no actor's stream waits behind another's.
    ///
    /// # Errors
    /// A numerical fault in training, a file that cannot be written, a failed link.
    pub fn pump(&mut self, link: &mut dyn Link) -> anyhow::Result<Pumped> {
        let mut pumped = Pumped::default();
        let started = Instant::now();
        while !self.done() && started.elapsed() < PUMP_BUDGET {
            pumped.stop |= self.collect(link, &mut pumped.worked)?;
            if pumped.stop {
                break;
            }
            let Some(batch) = self.next_in_turn() else { break };
            self.take(&batch)?;
            self.train_owed(link)?;
            self.validate_if_due()?;
            self.publish_status(link, false)?;
        }
        if self.config.replay_ratio == 0.0 && self.learner.ready() && !self.done() {
            self.update(link)?;
            pumped.worked = true;
        }
        self.collect_validation(false)?;
        if self.last_status.elapsed() >= STATUS_INTERVAL {
            self.publish_status(link, false)?;
        }
        self.merge_rejected(link.rejected());
        Ok(pumped)
    }

    /// Receives everything waiting, queueing transition batches per actor slot; true if
    /// the launcher said stop.
    fn collect(&mut self, link: &mut dyn Link, worked: &mut bool) -> anyhow::Result<bool> {
        while let Some(message) = link.receive()? {
            *worked = true;
            match message {
                Message::Transitions(batch) => match self.check(&batch) {
                    Ok(()) => self.inbox[batch.actor as usize].push_back(batch),
                    Err(reason) => {
                        self.summary.refused_batches += 1;
                        self.summary.last_refusal = Some(reason);
                    }
                },
                Message::Stats(stats) => self.record(&stats),
                Message::Control(Control::Stop) => return Ok(true),
                Message::Control(Control::Heartbeat) => self.last_heartbeat = Instant::now(),
                Message::Weights(_) | Message::Status(_) => {}
            }
        }
        Ok(false)
    }

    /// The oldest queued batch of the next slot in turn that has one.
    fn next_in_turn(&mut self) -> Option<TransitionBatch> {
        let slots = self.inbox.len();
        (0..slots).find_map(|offset| {
            let slot = (self.turn + offset) % slots;
            let batch = self.inbox[slot].pop_front()?;
            self.turn = (slot + 1) % slots;
            Some(batch)
        })
    }

    /// Takes a batch that fits the run into replay.
    fn take(&mut self, batch: &TransitionBatch) -> anyhow::Result<()> {
        let slot = batch.actor as usize;
        let (credit, actor) = (&mut self.credit[slot], &mut self.summary.actors[slot]);
        if credit.incarnation != batch.incarnation || !self.heard[slot] {
            *credit = ActorCredit { incarnation: batch.incarnation, transitions: 0 };
            self.expected_sequence[slot] = 0;
            self.heard[slot] = true;
            actor.incarnations += 1;
        }
        if batch.sequence != self.expected_sequence[slot] {
            actor.sequence_gaps += 1;
        }
        self.expected_sequence[slot] = batch.sequence + 1;
        credit.transitions += batch.len() as u64;
        actor.transitions += batch.len() as u64;
        actor.batches += 1;
        actor.newest_weights_version = actor.newest_weights_version.max(batch.weights_version);

        self.weights_lag[slot] = self.version.saturating_sub(batch.weights_version);
        self.learner.observe(batch);
        self.episodes += batch.finished_episodes.len() as u64;
        let step = self.learner.env_steps();
        for episode in &batch.finished_episodes {
            self.scalars.add("charts/episodic_return", step, episode.total_reward)?;
            self.scalars.add("charts/episodic_length", step, f64::from(episode.steps))?;
        }
        self.owed_updates += self.config.replay_ratio * batch.len() as f64;
        Ok(())
    }

    fn check(&self, batch: &TransitionBatch) -> Result<(), String> {
        if batch.actor >= self.config.slots() {
            return Err(format!(
                "actor slot {} in a run of {} actor slots",
                batch.actor,
                self.config.slots()
            ));
        }
        if batch.observation_len != self.inputs {
            return Err(format!(
                "observations of {} values, the env has {}",
                batch.observation_len, self.inputs
            ));
        }
        if let Some(action) = batch.actions.iter().find(|&&a| usize::from(a) >= self.actions) {
            return Err(format!("action {action}, the env has {}", self.actions));
        }
        if let Some(steps) = batch.steps.iter().find(|&&k| k == 0 || usize::from(k) > self.config.n_step) {
            return Err(format!(
                "a transition of {steps} env steps in a run of {}-step returns",
                self.config.n_step
            ));
        }
        Ok(())
    }

    fn record(&mut self, stats: &ActorStats) {
        if let Some(waiting) = self.waiting_seconds.get_mut(stats.actor as usize) {
            *waiting = stats.waiting_seconds;
        }
        if let Some(actor) = self.summary.actors.get_mut(stats.actor as usize) {
            actor.last_stats = Some(ActorStatsSummary {
                env_steps: stats.env_steps,
                episodes: stats.episodes,
                waiting_seconds: stats.waiting_seconds,
            });
        }
    }

    fn train_owed(&mut self, link: &mut dyn Link) -> anyhow::Result<()> {
        if !self.learner.ready() {
            self.owed_updates = 0.0;
        }
        while self.owed_updates >= 1.0 {
            self.update(link)?;
            self.owed_updates -= 1.0;
        }
        Ok(())
    }

    fn update(&mut self, link: &mut dyn Link) -> anyhow::Result<()> {
        self.learner.set_progress(self.episodes as f64 / self.config.episodes as f64);
        let started = Instant::now();
        let stats = self.learner.update()?;
        self.update_time += started.elapsed();
        self.window.loss += f64::from(stats.loss);
        self.window.q_taken += f64::from(stats.q_taken);
        if self.learner.updates().is_multiple_of(SCALARS_EVERY) {
            self.log_rates()?;
        }
        if self.learner.updates().is_multiple_of(self.config.sync_every) {
            self.version += 1;
            self.publish_weights(link)?;
        }
        Ok(())
    }

    /// Sends the online network as weights version `self.version`.
    fn publish_weights(&mut self, link: &mut dyn Link) -> anyhow::Result<()> {
        let Message::Weights(snapshot) = &mut self.weights else { unreachable!("made as weights") };
        self.learner.refresh_snapshot(snapshot, self.version);
        link.send(&self.weights)?;
        Ok(())
    }

    /// Logs the window's means and rates, CleanRL's names, and each actor's lag and wait.
    fn log_rates(&mut self) -> anyhow::Result<()> {
        let (steps, updates) = (self.learner.env_steps(), self.learner.updates());
        let w = &self.window;
        let seconds = w.since.elapsed().as_secs_f64().max(1e-9);
        let count = updates.saturating_sub(w.updates).max(1) as f64;
        let rows = [
            ("losses/td_loss".to_owned(), w.loss / count),
            ("losses/q_values".to_owned(), w.q_taken / count),
            ("charts/SPS".to_owned(), steps.saturating_sub(w.env_steps) as f64 / seconds),
            ("charts/updates_per_second".to_owned(), updates.saturating_sub(w.updates) as f64 / seconds),
            ("charts/epsilon".to_owned(), self.config.epsilon_at(steps)),
            ("charts/learning_rate".to_owned(), self.config.learner.step_size().after(updates)),
            ("charts/gamma".to_owned(), self.config.learner.discount().after(updates)),
        ];
        let actors =
            self.weights_lag.iter().zip(&self.waiting_seconds).enumerate().flat_map(|(slot, (lag, wait))| {
                [
                    (format!("actors/{slot}/weights_lag"), *lag as f64),
                    (format!("actors/{slot}/waiting_seconds"), *wait),
                ]
            });
        for (tag, value) in rows.into_iter().chain(actors) {
            self.scalars.add(&tag, steps, value)?;
        }
        self.window = ScalarWindow::new(steps, updates);
        Ok(())
    }

    fn publish_status(&mut self, link: &mut dyn Link, finished: bool) -> anyhow::Result<()> {
        let status = LearnerStatus {
            episodes: self.episodes,
            env_steps: self.learner.env_steps(),
            updates: self.learner.updates(),
            weights_version: self.version,
            consumed: self.credit.clone(),
            last_validation: self.validations.last().map(|row| row.mean_reward),
            finished,
        };
        link.send(&Message::Status(status))?;
        self.last_status = Instant::now();
        Ok(())
    }

    fn validate_if_due(&mut self) -> anyhow::Result<()> {
        // The last validation of a run must not be skipped for an earlier one in flight.
        self.collect_validation(self.done())?;
        if self.config.validation_episodes == 0
            || self.episodes < self.next_validation
            || self.pending.is_some()
        {
            return Ok(());
        }
        // Saved before the schedule moves on, so a run resumed from it validates here again.
        self.save_checkpoint()?;
        self.next_validation += self.config.validation_interval;
        let row = ValidationRow {
            episode: self.episodes,
            env_steps: self.learner.env_steps(),
            updates: self.learner.updates(),
            epsilon: self.config.epsilon_at(self.learner.env_steps()),
            wall_seconds: self.wall_seconds(),
            mean_reward: f64::NAN,
            mean_reward_stderr: None,
            mcv1_score: None,
            success_rate: None,
            control_score: None,
            preheat_score: None,
        };
        let snapshot = self.learner.snapshot(self.version);
        let parameters = snapshot.parameters.clone();
        let (spec, episodes) = (self.spec, self.config.validation_episodes);
        let seed = derive_seed(self.config.seed, VALIDATION_STREAM);
        let (sender, result) = mpsc::channel();
        let work = move |workers: usize| {
            let q = QFunction::new(&snapshot).expect("the learner's own snapshot fits its layout");
            // The receiver is gone only when the loop gave up; nothing to report then.
            drop(sender.send(evaluate(&spec, || q.clone(), episodes, seed, workers)));
        };
        match self.mode {
            ValidationMode::Inline => work(self.validation_threads),
            ValidationMode::Background => drop(std::thread::spawn(move || work(1))),
        }
        self.pending = Some(Pending { row, result, parameters });
        self.collect_validation(self.mode == ValidationMode::Inline)
    }

    /// Logs the validation in flight once its result is there (`wait`: block for it).
    fn collect_validation(&mut self, wait: bool) -> anyhow::Result<()> {
        let Some(pending) = &self.pending else { return Ok(()) };
        let result = if wait {
            pending.result.recv().ok()
        } else {
            match pending.result.try_recv() {
                Err(mpsc::TryRecvError::Empty) => return Ok(()),
                outcome => outcome.ok(),
            }
        };
        let Pending { mut row, parameters, .. } = self.pending.take().expect("checked above");
        let result = result.context("the validation thread failed")?;
        fill(&mut row, &result);
        let is_best =
            row.mean_reward.is_finite() && self.best_reward.is_none_or(|best| row.mean_reward > best);
        if is_best || self.config.keep_validated {
            let layout = self.config.network_layout(&self.spec);
            let network = QNetwork::from_parameters(&layout, &parameters, &Backend::Flex.device());
            if is_best {
                self.run.write_model(RunDir::BEST, &network)?;
                self.best_reward = Some(row.mean_reward);
            }
            if self.config.keep_validated {
                self.run.write_model(&RunDir::validated(row.episode), &network)?;
            }
        }
        self.log.serialize(&row)?;
        self.log.flush()?;
        // Every number of the row, as validation/NAME at the step it was taken at.
        if let serde_json::Value::Object(fields) = serde_json::to_value(&row)? {
            for (name, value) in fields {
                if let Some(value) = value.as_f64() {
                    self.scalars.add(&format!("validation/{name}"), row.env_steps, value)?;
                }
            }
        }
        self.scalars.flush()?;
        self.validations.push(row);
        Ok(())
    }

    /// Writes `averaged.bin`, one network of the mean weights of the last `average_last`
    /// validated networks (their kept files), where the config asks for it. The config's
    /// checks make a run validate at least that often; one that did not writes none and
    /// says so, and its other files stand (its model is already written).
    fn write_averaged(&self) -> anyhow::Result<()> {
        let last = usize::try_from(self.config.average_last)?;
        if last == 0 {
            return Ok(());
        }
        let Some(from) = self.validations.len().checked_sub(last) else {
            eprintln!(
                "{}: no {} written: the run validated {} times, average_last is {last}",
                self.run.path().display(),
                RunDir::AVERAGED,
                self.validations.len()
            );
            return Ok(());
        };
        let layout = self.config.network_layout(&self.spec);
        let members = self.validations[from..]
            .iter()
            .map(|row| load_snapshot(&self.run.path().join(RunDir::validated(row.episode)), &layout))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let mean = mean_weights(&members)?;
        let network = QNetwork::from_parameters(&layout, &mean.parameters, &Backend::Flex.device());
        self.run.write_model(RunDir::AVERAGED, &network)
    }

    fn merge_rejected(&mut self, rejected: &Rejected) {
        self.summary.rejected_messages =
            rejected.by_reason.iter().map(|(reason, n)| ((*reason).to_owned(), *n)).collect();
    }

    /// Finishes the run: waits for a validation in flight, writes the final model and
    /// `summary.json`, and tells everyone training is over.
    ///
    /// # Errors
    /// If a file cannot be written or the link fails.
    pub fn finish(mut self, link: &mut dyn Link) -> anyhow::Result<RunSummary> {
        self.collect_validation(true)?;
        self.run.write_model(RunDir::MODEL, &self.learner.model())?;
        self.write_averaged()?;
        self.merge_rejected(link.rejected());
        self.summary.episodes = self.episodes;
        self.summary.env_steps = self.learner.env_steps();
        self.summary.updates = self.learner.updates();
        self.summary.weights_published = self.version + 1;
        self.summary.wall_seconds = self.wall_seconds();
        self.summary.last_validation = self.validations.last().cloned();
        self.scalars.flush()?;
        let file = SummaryFile {
            summary: &self.summary,
            process_cpu_seconds: crate::cpu::process_seconds(),
            update_seconds: self.update_time.as_secs_f64(),
            actor_hosts: &self.hosts,
            network: self.network.as_ref(),
        };
        let json = serde_json::to_string_pretty(&file).context("serialising the summary")?;
        self.run.write(RunDir::SUMMARY, json.as_bytes())?;
        self.publish_status(link, true)?;
        Ok(self.summary)
    }

    /// Saves the whole state as the checkpoint, for a run cut short, after the
    /// validation in flight; returns how to go on from it.
    ///
    /// # Errors
    /// If it cannot be written.
    pub fn checkpoint(&mut self) -> anyhow::Result<String> {
        self.collect_validation(true)?;
        self.save_checkpoint()?;
        Ok(self.run.resume_hint())
    }

    fn save_checkpoint(&mut self) -> anyhow::Result<()> {
        // On disk before the checkpoint counts them, so a resume finds them all.
        self.scalars.flush()?;
        let checkpoint = Checkpoint {
            config: toml::to_string(&self.config).context("serialising the config")?,
            learner: self.learner.state()?,
            progress: LoopState {
                weights_version: self.version,
                episodes: self.episodes,
                owed_updates: self.owed_updates,
                next_validation: self.next_validation,
                validations: self.validations.clone(),
                summary: self.summary.clone(),
                wall_seconds: self.wall_seconds(),
                scalars: self.scalars.records(),
                best_reward: self.best_reward,
            },
        };
        let bytes = postcard::to_allocvec(&checkpoint).context("serialising the checkpoint")?;
        self.run.write_sealed(RunDir::CHECKPOINT, Sealed::Checkpoint, &bytes)
    }
}

fn fill(row: &mut ValidationRow, result: &Evaluation) {
    row.mean_reward = result.training_reward.mean().unwrap_or(f64::NAN);
    row.mean_reward_stderr = result.training_reward.std_error();
    match result.metrics.report() {
        MetricsReport::MountainCar(r) => (row.mcv1_score, row.success_rate) = (r.mean_reward, r.success_rate),
        MetricsReport::TempReg(r) => {
            (row.control_score, row.preheat_score) = (r.control_score, r.preheat_score)
        }
    }
}

#[cfg(test)]
mod tests {
    use protocol::{FinishedEpisode, TransitionBatch};
    use transport::Role;
    use transport::local::LocalHub;

    use super::*;
    use crate::config::tests::small_config;

    fn batch(actor: u32, sequence: u64, observation_len: usize) -> TransitionBatch {
        let mut batch = TransitionBatch::new(actor, observation_len);
        batch.sequence = sequence;
        let observation = vec![0.0; observation_len];
        batch.push(&observation, 1, -1.0, &observation, false, 1);
        batch
    }

    #[test]
    fn actors_are_served_in_turn_and_misfits_are_refused() {
        let config = small_config(2);
        let spec = config.validate().unwrap();
        let dir = tempfile::tempdir().unwrap();
        let run = RunDir::create(&dir.path().join("run"), &config).unwrap();
        let hub = LocalHub::new(2);
        let (mut link, mut watch) = (hub.link(Role::Learner), hub.link(Role::Supervisor));
        let (mut first, mut second) = (hub.link(Role::Actor(0)), hub.link(Role::Actor(1)));
        for sequence in 0..3 {
            first.send(&Message::Transitions(batch(0, sequence, 2))).unwrap();
        }
        second.send(&Message::Transitions(batch(1, 0, 2))).unwrap();
        second.send(&Message::Transitions(batch(1, 1, 3))).unwrap();
        second.send(&Message::Transitions(batch(1, 5, 2))).unwrap();

        let mut learner =
            LearnerLoop::new(&spec, &config, &run, ValidationMode::Inline, Start::Fresh).unwrap();
        assert!(learner.pump(&mut link).unwrap().worked);
        let mut taken = Vec::new();
        while let Some(Message::Status(status)) = watch.receive().unwrap() {
            taken.push(status.consumed.iter().map(|c| c.transitions).collect::<Vec<_>>());
        }
        assert_eq!(taken, [vec![1, 0], vec![1, 1], vec![2, 1], vec![2, 2], vec![3, 2]]);
        assert_eq!(learner.summary.actors[1].sequence_gaps, 1);
        // Two transitions fill the batch; each one after that owes an update.
        assert_eq!(learner.learner.updates(), 4);
        assert_eq!(learner.summary.last_refusal.as_deref(), Some("observations of 3 values, the env has 2"));
        let mut two_steps = batch(0, 3, 2);
        two_steps.steps[0] = 2;
        first.send(&Message::Transitions(two_steps)).unwrap();
        learner.pump(&mut link).unwrap();

        let summary = learner.finish(&mut link).unwrap();
        assert_eq!(summary.refused_batches, 2);
        let refusal = summary.last_refusal.as_deref();
        assert_eq!(refusal, Some("a transition of 2 env steps in a run of 1-step returns"));
        assert_eq!(summary.actors[0].transitions, 3);
        assert!(run.path().join(RunDir::SUMMARY).exists() && run.path().join(RunDir::MODEL).exists());
    }

    /// One batch of the actor of slot 0: four transitions, `episodes` of them ending one.
    fn episode_batch(sequence: u64, episodes: usize) -> TransitionBatch {
        let mut batch = TransitionBatch::new(0, 2);
        batch.sequence = sequence;
        for k in 0..4 {
            let x = (sequence * 4 + k) as f32 / 100.0 - 0.5;
            batch.push(&[x, 0.01], (k % 3) as u8, -1.0, &[x + 0.01, 0.02], false, 1);
        }
        batch.finished_episodes = vec![FinishedEpisode { steps: 200, total_reward: -200.0 }; episodes];
        batch
    }

    fn feed(
        learner: &mut LearnerLoop,
        actor: &mut dyn Link,
        link: &mut dyn Link,
        batches: &[TransitionBatch],
    ) {
        for batch in batches {
            actor.send(&Message::Transitions(batch.clone())).unwrap();
            learner.pump(link).unwrap();
        }
    }

    fn rows(run: &RunDir) -> Vec<ValidationRow> {
        let mut log = csv::Reader::from_path(run.path().join(RunDir::VALIDATION)).unwrap();
        log.deserialize().collect::<Result<_, _>>().unwrap()
    }

    /// What a row says apart from its wall time.
    fn measured(row: &ValidationRow) -> ValidationRow {
        ValidationRow { wall_seconds: 0.0, ..row.clone() }
    }

    /// A learner killed after a checkpoint and resumed from it: the counters, weights and
    /// log are those of the checkpoint, the validation it was taken for comes again with
    /// the same result, and from there it learns exactly as the original did.
    #[test]
    fn a_resumed_loop_goes_on_from_its_checkpoint() {
        let mut config = small_config(1);
        (config.validation_interval, config.validation_episodes) = (1, 2);
        let spec = config.validate().unwrap();
        let dir = tempfile::tempdir().unwrap();
        let run = RunDir::create(&dir.path().join("run"), &config).unwrap();
        let hub = LocalHub::new(1);
        let (mut link, mut actor) = (hub.link(Role::Learner), hub.link(Role::Actor(0)));
        let mut original =
            LearnerLoop::new(&spec, &config, &run, ValidationMode::Inline, Start::Fresh).unwrap();
        original.announce(&mut link).unwrap();
        // Episodes end in the first two batches: validations at episodes 1 and 2, each
        // after a checkpoint; the one of episode 2 is the newest.
        let batches: Vec<_> = (0..6).map(|k| episode_batch(k, usize::from(k < 2))).collect();
        feed(&mut original, &mut actor, &mut link, &batches[..2]);
        let at_checkpoint = (original.learner.env_steps(), original.learner.updates(), original.version);
        let logged = rows(&run);
        assert_eq!(logged.iter().map(|r| r.episode).collect::<Vec<_>>(), [1, 2]);
        feed(&mut original, &mut actor, &mut link, &batches[2..4]);

        let mut resumed =
            LearnerLoop::new(&spec, &config, &run, ValidationMode::Inline, Start::Resume).unwrap();
        assert_eq!((resumed.learner.env_steps(), resumed.learner.updates(), resumed.version), at_checkpoint);
        assert_eq!(rows(&run).iter().map(measured).collect::<Vec<_>>(), [measured(&logged[0])]);
        resumed.announce(&mut link).unwrap();
        assert_eq!(
            rows(&run).iter().map(measured).collect::<Vec<_>>(),
            logged.iter().map(measured).collect::<Vec<_>>()
        );

        // From a checkpoint of the same moment, both learn the same from the same batches.
        original.checkpoint().unwrap();
        let mut resumed =
            LearnerLoop::new(&spec, &config, &run, ValidationMode::Inline, Start::Resume).unwrap();
        let mut resumed_actor = hub.link(Role::Actor(0));
        feed(&mut original, &mut actor, &mut link, &batches[4..]);
        feed(&mut resumed, &mut resumed_actor, &mut link, &batches[4..]);
        assert_eq!(resumed.learner.updates(), original.learner.updates());
        assert_eq!(resumed.snapshot().parameters, original.snapshot().parameters);
    }

    #[test]
    fn a_damaged_checkpoint_or_one_of_another_config_is_refused() {
        let config = small_config(1);
        let spec = config.validate().unwrap();
        let dir = tempfile::tempdir().unwrap();
        let run = RunDir::create(&dir.path().join("run"), &config).unwrap();
        let resume = |config: &TrainConfig| {
            LearnerLoop::new(&spec, config, &run, ValidationMode::Inline, Start::Resume)
                .err()
                .unwrap()
                .to_string()
        };
        assert!(resume(&config).contains("reading"));
        let mut learner =
            LearnerLoop::new(&spec, &config, &run, ValidationMode::Inline, Start::Fresh).unwrap();
        learner.checkpoint().unwrap();
        // Every key but the episode budget must be the checkpoint's, each difference named.
        let mut other = config.clone();
        other.learner.hidden = vec![5];
        other.learner.learning_rate = 0.25;
        other.seed = 7;
        other.actors = 2;
        let refusal = resume(&other);
        for difference in [
            "learner.hidden: [4] there, [5] now",
            "learner.learning_rate: 0.0005 there, 0.25 now",
            "seed: 0 there, 7 now",
            "actors: 1 there, 2 now",
        ] {
            assert!(refusal.contains(difference), "{difference}: {refusal}");
        }
        assert!(refusal.contains("only --episodes may change"), "{refusal}");
        let longer = TrainConfig { episodes: config.episodes + 10, ..config.clone() };
        LearnerLoop::new(&spec, &longer, &run, ValidationMode::Inline, Start::Resume).unwrap();
        let path = run.path().join(RunDir::CHECKPOINT);
        let mut bytes = std::fs::read(&path).unwrap();
        let last = bytes.len() - 1;
        bytes[last] ^= 0x40;
        std::fs::write(&path, &bytes).unwrap();
        assert!(resume(&config).contains("checksum does not match"));
    }

    /// A loss that stops being a number ends training with an error that names the last
    /// good checkpoint, which stays as it was.
    #[test]
    fn a_numerical_fault_names_the_last_good_checkpoint() {
        let mut config = small_config(1);
        config.learner.learning_rate = 1e30;
        let spec = small_config(1).validate().unwrap();
        let dir = tempfile::tempdir().unwrap();
        let run = RunDir::create(&dir.path().join("run"), &config).unwrap();
        let hub = LocalHub::new(1);
        let (mut link, mut actor) = (hub.link(Role::Learner), hub.link(Role::Actor(0)));
        let mut learner =
            LearnerLoop::new(&spec, &config, &run, ValidationMode::Inline, Start::Fresh).unwrap();
        learner.checkpoint().unwrap();
        let checkpoint = std::fs::read(run.path().join(RunDir::CHECKPOINT)).unwrap();
        let fault = (0..100).find_map(|k| {
            let mut batch = episode_batch(k, 0);
            batch.rewards.iter_mut().for_each(|r| *r = 1e30);
            actor.send(&Message::Transitions(batch)).unwrap();
            learner.pump(&mut link).err()
        });
        let message = learner.stopped(&fault.expect("the loss diverges")).to_string();
        assert!(message.contains("training stopped"), "{message}");
        assert!(message.contains("checkpoint.bin") && message.contains("--resume"), "{message}");
        assert_eq!(std::fs::read(run.path().join(RunDir::CHECKPOINT)).unwrap(), checkpoint);
    }
}
