//! Replay memories: a uniform ring buffer and proportional prioritised replay (PER) on a
//! sum-tree, both over the same flat, preallocated transition storage.

use protocol::TransitionBatch;
use rand::RngExt;
use serde::{Deserialize, Serialize};

use envs::EnvRng;

/// Transitions in flat arrays, overwritten oldest first once full.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Storage {
    capacity: usize,
    observation_len: usize,
    len: usize,
    next: usize,
    observations: Vec<f32>,
    next_observations: Vec<f32>,
    actions: Vec<i64>,
    rewards: Vec<f32>,
    bootstrap: Vec<f32>,
    steps: Vec<u8>,
}

impl Storage {
    fn new(capacity: usize, observation_len: usize) -> Self {
        Self {
            capacity,
            observation_len,
            len: 0,
            next: 0,
            observations: vec![0.0; capacity * observation_len],
            next_observations: vec![0.0; capacity * observation_len],
            actions: vec![0; capacity],
            rewards: vec![0.0; capacity],
            bootstrap: vec![0.0; capacity],
            steps: vec![1; capacity],
        }
    }

    /// Whether arrays read back from a file fit together and the shape asked for.
    fn check(&self, capacity: usize, observation_len: usize) -> Result<(), String> {
        let rows = capacity * observation_len;
        let consistent = self.observations.len() == rows
            && self.next_observations.len() == rows
            && [self.actions.len(), self.rewards.len(), self.bootstrap.len(), self.steps.len()]
                == [capacity; 4]
            && self.len <= capacity
            && self.next < capacity.max(1);
        if (self.capacity, self.observation_len) != (capacity, observation_len) {
            Err(format!(
                "a memory of {} transitions of {} values, the config asks for {capacity} of {observation_len}",
                self.capacity, self.observation_len
            ))
        } else if !consistent {
            Err("the replay memory's arrays do not fit together".to_owned())
        } else {
            Ok(())
        }
    }

    /// Stores transition `k` of `batch` and returns the slot it went to.
    fn insert(&mut self, batch: &TransitionBatch, k: usize) -> usize {
        let slot = self.next;
        let n = self.observation_len;
        let row = k * n..(k + 1) * n;
        self.observations[slot * n..(slot + 1) * n].copy_from_slice(&batch.observations[row.clone()]);
        self.next_observations[slot * n..(slot + 1) * n].copy_from_slice(&batch.next_observations[row]);
        self.actions[slot] = i64::from(batch.actions[k]);
        self.rewards[slot] = batch.rewards[k];
        self.bootstrap[slot] = if batch.terminated[k] { 0.0 } else { 1.0 };
        self.steps[slot] = batch.steps[k];
        self.next = (self.next + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
        slot
    }

    /// Copies the rows of `out.indices` into `out`. Inlined with the two envs' row
    /// lengths as constants, a row's copy compiles to a few moves, where a length known
    /// only at run time is a `memmove` call per row (13% of PER's sample and update at
    /// 100k, docs/perf/per-profile-100k-walk.txt).
    fn gather(&self, out: &mut SampledBatch) {
        match self.observation_len {
            envs::mountain_car::OBSERVATION_LEN => self.gather_rows(envs::mountain_car::OBSERVATION_LEN, out),
            envs::tempreg::OBSERVATION_LEN => self.gather_rows(envs::tempreg::OBSERVATION_LEN, out),
            n => self.gather_rows(n, out),
        }
    }

    #[inline(always)]
    fn gather_rows(&self, n: usize, out: &mut SampledBatch) {
        let len = out.indices.len();
        out.observations.resize(len * n, 0.0);
        out.next_observations.resize(len * n, 0.0);
        out.actions.resize(len, 0);
        out.rewards.resize(len, 0.0);
        out.bootstrap.resize(len, 0.0);
        out.steps.resize(len, 1);
        let rows = out.observations.chunks_exact_mut(n).zip(out.next_observations.chunks_exact_mut(n));
        for (k, (&i, (row, next_row))) in out.indices.iter().zip(rows).enumerate() {
            row.copy_from_slice(&self.observations[i * n..(i + 1) * n]);
            next_row.copy_from_slice(&self.next_observations[i * n..(i + 1) * n]);
            out.actions[k] = self.actions[i];
            out.rewards[k] = self.rewards[i];
            out.bootstrap[k] = self.bootstrap[i];
            out.steps[k] = self.steps[i];
        }
    }
}

/// A sampled minibatch, reused from update to update so sampling does not allocate.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SampledBatch {
    /// Slots the transitions came from (for priority updates).
    pub indices: Vec<usize>,
    /// Observations, row-major.
    pub observations: Vec<f32>,
    /// Actions taken.
    pub actions: Vec<i64>,
    /// Rewards.
    pub rewards: Vec<f32>,
    /// Next observations, row-major.
    pub next_observations: Vec<f32>,
    /// 0 where the transition terminated (no bootstrap), 1 elsewhere.
    pub bootstrap: Vec<f32>,
    /// Env steps each transition spans (`k` of its discount γ^k).
    pub steps: Vec<u8>,
    /// Importance-sampling weights (all 1 for uniform replay).
    pub weights: Vec<f32>,
    /// The draws of prioritised sampling, kept to reuse their room.
    masses: Vec<f64>,
}

impl SampledBatch {
    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.indices.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }
}

/// Priorities in blocks of [`BLOCK`], under a binary tree of the blocks' sums.
///
/// A sample's descent ends in one block, read from start to end (two cache lines),
/// where a tree over single priorities would read its last four levels from four
/// places in memory (measured: 100k memory −10%, 1M −19%; docs/perf/README.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SumTree {
    priorities: Vec<f64>,
    /// Leaves of the tree over blocks (block count rounded up to a power of two).
    block_leaves: usize,
    /// Node 1 is the root, node `k` has children `2k` and `2k + 1`, and node
    /// `block_leaves + b` is the sum of block `b`, added from its start.
    sums: Vec<f64>,
    /// Nodes whose sums a batch of sets has changed, one level at a time; empty
    /// between calls.
    #[serde(skip)]
    stale: Vec<usize>,
}

/// Priorities per block of the sum-tree.
pub const BLOCK: usize = 16;

impl SumTree {
    /// A tree of zeros with room for `capacity` priorities.
    pub fn new(capacity: usize) -> Self {
        let (blocks, block_leaves) = Self::shape(capacity);
        Self {
            priorities: vec![0.0; blocks * BLOCK],
            block_leaves,
            sums: vec![0.0; 2 * block_leaves],
            stale: Vec::new(),
        }
    }

    /// Blocks, and leaves of the tree over them, for `capacity` priorities.
    fn shape(capacity: usize) -> (usize, usize) {
        let blocks = capacity.div_ceil(BLOCK).max(1);
        (blocks, blocks.next_power_of_two())
    }

    /// Whether this tree's arrays are those of `SumTree::new(capacity)`.
    pub fn fits(&self, capacity: usize) -> bool {
        let (blocks, block_leaves) = Self::shape(capacity);
        (self.priorities.len(), self.block_leaves, self.sums.len())
            == (blocks * BLOCK, block_leaves, 2 * block_leaves)
    }

    /// Sum of all priorities.
    pub fn total(&self) -> f64 {
        self.sums[1]
    }

    /// Priority at `index`.
    pub fn get(&self, index: usize) -> f64 {
        self.priorities[index]
    }

    fn block(&self, block: usize) -> &[f64] {
        &self.priorities[block * BLOCK..(block + 1) * BLOCK]
    }

    /// Sets each `(index, priority)` in order (a later one for the same index wins),
    /// then recomputes each sum above them once, level by level: a batch of sorted
    /// indices, such as a stratified sample's, shares the upper levels of its paths.
    /// From the level where the changed nodes are an eighth of all, every node above is
    /// recomputed in one pass, cheaper there than finding the changed ones.
    pub fn set_many(&mut self, priorities: impl IntoIterator<Item = (usize, f64)>) {
        let mut stale = std::mem::take(&mut self.stale);
        for (index, priority) in priorities {
            self.priorities[index] = priority;
            let node = self.block_leaves + index / BLOCK;
            if stale.last() != Some(&node) {
                stale.push(node);
            }
        }
        for &node in &stale {
            self.sums[node] = self.block(node - self.block_leaves).iter().sum();
        }
        // The stale nodes are all on one level, of `width` nodes.
        let mut width = self.block_leaves;
        while width > 1 {
            if 8 * stale.len() >= width {
                for node in (1..width).rev() {
                    self.sums[node] = self.sums[2 * node] + self.sums[2 * node + 1];
                }
                break;
            }
            stale.iter_mut().for_each(|node| *node /= 2);
            stale.dedup();
            for &node in &stale {
                self.sums[node] = self.sums[2 * node] + self.sums[2 * node + 1];
            }
            width /= 2;
        }
        stale.clear();
        self.stale = stale;
    }

    /// The index whose cumulative range holds `mass` in `[0, total)`. Never returns a
    /// leaf of zero priority, even when rounding puts `mass` at the very end.
    pub fn find(&self, mass: f64) -> usize {
        let (block, mass) = self.descend(1, mass);
        self.scan(block, mass)
    }

    /// [`SumTree::find`] for each of `masses` into `indices`; the masses are
    /// overwritten. When they ascend, as a stratified sample's do, one walk along the
    /// level with about four nodes per mass puts each in its node there, so the
    /// descents start below the upper levels, whose branches they mispredict (a mass
    /// below the one before starts the walk again). Every block is scanned after every
    /// descent, so that no block's read waits behind a descent.
    pub fn find_many(&self, masses: &mut [f64], indices: &mut Vec<usize>) {
        indices.clear();
        let level = (4 * masses.len()).next_power_of_two().min(self.block_leaves);
        let (mut node, mut before) = (level, 0.0);
        for mass in masses.iter_mut() {
            if *mass < before {
                (node, before) = (level, 0.0);
            }
            while node + 1 < 2 * level && before + self.sums[node] <= *mass {
                before += self.sums[node];
                node += 1;
            }
            // A mass at the end (rounding) goes back to the last node with priority.
            while self.sums[node] <= 0.0 && node > level {
                node -= 1;
                before -= self.sums[node];
            }
            let (block, rest) = self.descend(node, *mass - before);
            indices.push(block);
            *mass = rest;
        }
        for (index, &mass) in indices.iter_mut().zip(masses.iter()) {
            *index = self.scan(*index, mass);
        }
    }

    /// The block under `node` whose range holds `mass` (counted from the node's
    /// start), and the mass left within it.
    fn descend(&self, mut node: usize, mut mass: f64) -> (usize, f64) {
        while node < self.block_leaves {
            let left = 2 * node;
            if mass < self.sums[left] || self.sums[left + 1] <= 0.0 {
                node = left;
            } else {
                mass -= self.sums[left];
                node = left + 1;
            }
        }
        (node - self.block_leaves, mass)
    }

    /// The index in `block` whose range holds `mass`, the mass left by the descent.
    fn scan(&self, block: usize, mass: f64) -> usize {
        let priorities = self.block(block);
        // The block's sum was added in this order, so a mass under it stops in the block:
        // at the first priority whose running sum exceeds it, the count of those that do
        // not. Counted without branches, so scans of different blocks overlap.
        let mut cumulative = 0.0;
        let mut passed = 0;
        for &priority in priorities {
            cumulative += priority;
            passed += usize::from(cumulative <= mass);
        }
        let offset = if passed < BLOCK {
            passed
        } else {
            priorities.iter().rposition(|&priority| priority > 0.0).unwrap_or(0)
        };
        block * BLOCK + offset
    }
}

/// Proportional prioritisation: P(i) = p_i^τ / Σ p^τ with p = |δ| + ε.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Prioritized {
    tree: SumTree,
    /// Sampling exponent τ.
    pub exponent: f64,
    /// Importance-sampling exponent β, annealed by the caller.
    pub beta: f64,
    /// Added to |δ| so no transition becomes unsampleable.
    pub epsilon: f64,
    max_priority: f64,
    /// The new priorities of an update, raised to τ before they go into the tree;
    /// empty between calls.
    #[serde(skip)]
    powered: Vec<f32>,
}

impl Prioritized {
    fn new(capacity: usize, exponent: f64, beta: f64) -> Self {
        Self {
            tree: SumTree::new(capacity),
            exponent,
            beta,
            epsilon: 1e-6,
            max_priority: 1.0,
            powered: Vec::new(),
        }
    }
}

/// `x^y` for a positive normal `x` and a result in f32's normal range, as
/// 2^(y·log₂x) with short series for log₂ and 2^f: within 4e-6 of the exact value,
/// relatively, for the weights' and priorities' range (tested), and in arithmetic a
/// loop can vectorise, where libm's `powf`, a call per value, was a fifth of PER's
/// sample and update at 100k (docs/perf/per-profile-100k-blocks.txt).
fn pow(x: f32, y: f32) -> f32 {
    // Adding 1.5·2^23 leaves no bits for a fraction: rounds to the nearest integer
    // without a call.
    const ROUND: f32 = 12_582_912.0;
    let bits = x.to_bits();
    let mantissa = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
    // The mantissa in [√½, √2), where the series in t = (m-1)/(m+1) is shortest.
    let high = mantissa > std::f32::consts::SQRT_2;
    let mantissa = if high { 0.5 * mantissa } else { mantissa };
    let exponent = ((bits >> 23) & 0xff) as i32 - 127 + i32::from(high);
    let t = (mantissa - 1.0) / (mantissa + 1.0);
    let t2 = t * t;
    let ln_mantissa = 2.0 * t * (1.0 + t2 * (1.0 / 3.0 + t2 * (1.0 / 5.0 + t2 * (1.0 / 7.0 + t2 / 9.0))));
    let z = (y * (exponent as f32 + ln_mantissa * std::f32::consts::LOG2_E)).clamp(-126.0, 127.0);
    let shifted = z + ROUND;
    let whole = shifted - ROUND;
    let f = (z - whole) * std::f32::consts::LN_2;
    let exp_f =
        1.0 + f * (1.0 + f * (0.5 + f * (1.0 / 6.0 + f * (1.0 / 24.0 + f * (1.0 / 120.0 + f / 720.0)))));
    // `shifted`'s lowest bits are `whole` as an integer: read there, as `whole as i32`
    // (a saturating conversion) would keep the loops from vectorising.
    let biased_exponent = shifted.to_bits().wrapping_sub(ROUND.to_bits()).wrapping_add(127);
    exp_f * f32::from_bits(biased_exponent << 23)
}

/// Which replay memory a learner keeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ReplayKind {
    /// Uniform sampling with replacement, as DQN's.
    Uniform,
    /// Proportional prioritised replay (Schaul et al., 2016) on a sum-tree, with
    /// importance weights annealed to 1 over the run. As in the paper: priorities are
    /// |δ| + ε, and new transitions enter at the largest priority seen so far.
    Prioritized,
}

impl ReplayKind {
    /// Every kind, in the order the command line lists them.
    pub const ALL: [Self; 2] = [Self::Uniform, Self::Prioritized];

    /// The name used on the command line and in configs.
    pub fn name(self) -> &'static str {
        match self {
            Self::Uniform => "uniform",
            Self::Prioritized => "prioritized",
        }
    }
}

/// The two replay memories, over the same storage. They serialise whole, for
/// checkpoints that resume a run with the memory it had.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Replay {
    storage: Storage,
    prioritized: Option<Prioritized>,
}

impl Replay {
    /// Uniform sampling with replacement.
    pub fn uniform(capacity: usize, observation_len: usize) -> Self {
        Self { storage: Storage::new(capacity, observation_len), prioritized: None }
    }

    /// Proportional PER with sampling exponent `exponent` (τ) and initial `beta`.
    pub fn prioritized(capacity: usize, observation_len: usize, exponent: f64, beta: f64) -> Self {
        Self {
            storage: Storage::new(capacity, observation_len),
            prioritized: Some(Prioritized::new(capacity, exponent, beta)),
        }
    }

    /// Transitions held.
    pub fn len(&self) -> usize {
        self.storage.len
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.storage.len == 0
    }

    /// Whether a memory read back from a file is one of `capacity` transitions of
    /// `observation_len` values, prioritised or not as asked, with arrays that fit.
    ///
    /// # Errors
    /// What does not fit, in words.
    pub fn check(&self, capacity: usize, observation_len: usize, prioritized: bool) -> Result<(), String> {
        self.storage.check(capacity, observation_len)?;
        match &self.prioritized {
            None if prioritized => Err("a uniform replay memory, the config asks for PER".to_owned()),
            Some(_) if !prioritized => {
                Err("a prioritised replay memory, the config asks for uniform".to_owned())
            }
            Some(per) if !per.tree.fits(capacity) => {
                Err("the priority tree does not fit the memory".to_owned())
            }
            _ => Ok(()),
        }
    }

    /// The PER state, when prioritised.
    pub fn prioritization(&mut self) -> Option<&mut Prioritized> {
        self.prioritized.as_mut()
    }

    /// Stores every transition of `batch`; new ones get the current maximum priority.
    pub fn insert(&mut self, batch: &TransitionBatch) {
        self.insert_noting(batch, |_| ());
    }

    /// [`Replay::insert`], telling `written` each slot a transition went to (whatever was
    /// known of the transition there before is gone).
    pub fn insert_noting(&mut self, batch: &TransitionBatch, mut written: impl FnMut(usize)) {
        let storage = &mut self.storage;
        let mut insert = |k| {
            let slot = storage.insert(batch, k);
            written(slot);
            slot
        };
        match &mut self.prioritized {
            Some(per) => {
                let priority = per.max_priority.powf(per.exponent);
                per.tree.set_many((0..batch.len()).map(|k| (insert(k), priority)));
            }
            None => (0..batch.len()).for_each(|k| {
                insert(k);
            }),
        }
    }

    /// Samples `size` transitions into `out`: uniformly with replacement, or by priority
    /// with one draw per equal slice of the total mass (stratified), with
    /// importance-sampling weights (N·P(i))^-β normalised by the batch's largest.
    ///
    /// # Panics
    /// If the memory is empty.
    pub fn sample(&self, size: usize, rng: &mut EnvRng, out: &mut SampledBatch) {
        assert!(!self.is_empty(), "sampling from an empty replay memory");
        out.indices.clear();
        out.weights.clear();
        match &self.prioritized {
            None => {
                out.indices.extend((0..size).map(|_| rng.random_range(0..self.storage.len)));
                out.weights.resize(size, 1.0);
            }
            Some(per) => {
                let total = per.tree.total();
                let segment = total / size as f64;
                out.masses.clear();
                out.masses.extend((0..size).map(|j| ((j as f64 + rng.random::<f64>()) * segment).min(total)));
                per.tree.find_many(&mut out.masses, &mut out.indices);
                // (N·P(i))^-β over its largest, the weight of the smallest priority, is
                // (p_i / p_min)^-β: N and the total cancel.
                out.weights.extend(out.indices.iter().map(|&index| per.tree.get(index) as f32));
                let smallest = out.weights.iter().fold(f32::INFINITY, |smallest, &p| smallest.min(p));
                let beta = per.beta as f32;
                out.weights.iter_mut().for_each(|w| *w = pow(*w / smallest, -beta));
            }
        }
        self.storage.gather(out);
    }

    /// Sets the priorities of sampled slots from their TD errors; uniform replay ignores it.
    pub fn update_priorities(&mut self, indices: &[usize], td_errors: &[f32]) {
        if let Some(per) = &mut self.prioritized {
            let (epsilon, exponent) = (per.epsilon as f32, per.exponent as f32);
            let mut powered = std::mem::take(&mut per.powered);
            powered.extend(td_errors.iter().map(|delta| delta.abs()));
            let largest = powered.iter().fold(0.0f32, |largest, &p| largest.max(p));
            per.max_priority = per.max_priority.max(f64::from(largest) + per.epsilon);
            powered.iter_mut().for_each(|p| *p = pow(*p + epsilon, exponent));
            per.tree.set_many(indices.iter().zip(&powered).map(|(&index, &p)| (index, f64::from(p))));
            powered.clear();
            per.powered = powered;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use envs::rng_from_seed;

    fn batch(values: &[f32]) -> TransitionBatch {
        let mut b = TransitionBatch::new(0, 1);
        for &v in values {
            b.push(&[v], 1, v, &[v + 0.5], v < 0.0, 1);
        }
        b
    }

    #[test]
    fn ring_overwrites_the_oldest() {
        let mut replay = Replay::uniform(3, 1);
        replay.insert(&batch(&[1.0, 2.0, 3.0, 4.0]));
        assert_eq!(replay.len(), 3);
        let mut out = SampledBatch::default();
        replay.sample(300, &mut rng_from_seed(1), &mut out);
        let mut seen: Vec<f32> = out.rewards.clone();
        seen.sort_by(f32::total_cmp);
        seen.dedup();
        assert_eq!(seen, [2.0, 3.0, 4.0]);
        for k in 0..out.len() {
            assert_eq!(out.observations[k], out.rewards[k]);
            assert_eq!(out.next_observations[k], out.rewards[k] + 0.5);
        }
        assert!(out.weights.iter().all(|&w| w == 1.0));
    }

    #[test]
    fn sampled_rows_are_the_stored_rows() {
        // 2 and 9 (the two envs) are copied with constant lengths, 1 and 3 without.
        for n in [1, 2, 3, 9] {
            let mut stored = TransitionBatch::new(0, n);
            for i in 0..40 {
                let row: Vec<f32> = (0..n).map(|j| (10 * i + j) as f32).collect();
                let next: Vec<f32> = row.iter().map(|v| v + 0.5).collect();
                stored.push(&row, (i % 3) as u8, i as f32, &next, i % 4 == 0, (i % 5 + 1) as u8);
            }
            let mut replay = Replay::uniform(40, n);
            replay.insert(&stored);
            let mut out = SampledBatch::default();
            replay.sample(100, &mut rng_from_seed(n as u64), &mut out);
            assert_eq!((out.observations.len(), out.next_observations.len()), (100 * n, 100 * n));
            for (k, &i) in out.indices.iter().enumerate() {
                assert_eq!(out.observations[k * n..(k + 1) * n], stored.observations[i * n..(i + 1) * n]);
                assert_eq!(
                    out.next_observations[k * n..(k + 1) * n],
                    stored.next_observations[i * n..(i + 1) * n]
                );
                assert_eq!(out.actions[k], i64::from(stored.actions[i]));
                assert_eq!(out.rewards[k], stored.rewards[i]);
                assert_eq!(out.bootstrap[k], if stored.terminated[i] { 0.0 } else { 1.0 });
                assert_eq!(out.steps[k], stored.steps[i]);
            }
        }
    }

    #[test]
    fn terminated_transitions_do_not_bootstrap() {
        let mut replay = Replay::uniform(2, 1);
        replay.insert(&batch(&[-1.0, 1.0]));
        let mut out = SampledBatch::default();
        replay.sample(50, &mut rng_from_seed(2), &mut out);
        for k in 0..out.len() {
            assert_eq!(out.bootstrap[k], if out.rewards[k] < 0.0 { 0.0 } else { 1.0 });
        }
    }

    #[test]
    fn sum_tree_sums_and_finds() {
        let mut tree = SumTree::new(5);
        for (i, p) in [1.0, 2.0, 3.0, 4.0, 0.0].into_iter().enumerate() {
            tree.set_many([(i, p)]);
        }
        assert_eq!(tree.total(), 10.0);
        assert_eq!(
            [tree.find(0.0), tree.find(0.99), tree.find(1.0), tree.find(2.5), tree.find(9.99)],
            [0, 0, 1, 1, 3]
        );
        // Rounding at the very end never lands on an empty leaf.
        assert_eq!(tree.find(10.0), 3);
        tree.set_many([(1, 0.5)]);
        assert_eq!(tree.total(), 8.5);
    }

    /// Eight levels over 188 blocks, with empty stretches within and across blocks:
    /// every draw lands where a cumulative scan of the priorities puts it, one at a
    /// time or as a batch (ascending, or not), and the end of the mass on the last
    /// non-empty leaf.
    #[test]
    fn a_deep_sum_tree_finds_what_a_linear_scan_finds() {
        let capacity = 3000;
        let mut tree = SumTree::new(capacity);
        let mut rng = rng_from_seed(7);
        let mut priorities = vec![0.0; capacity];
        for round in 0..3 {
            for (i, p) in priorities.iter_mut().enumerate() {
                // Runs of 40 and single leaves left empty, changing per round.
                *p = if (i / 40 + round) % 5 == 0 || i % 7 == round {
                    0.0
                } else {
                    rng.random_range(0.1..2.0)
                };
            }
            tree.set_many(priorities.iter().copied().enumerate());
            let total: f64 = priorities.iter().sum();
            assert!((tree.total() - total).abs() < 1e-9 * total);
            let last = priorities.iter().rposition(|&p| p > 0.0).unwrap();
            let scan = |mass: f64| {
                let mut cumulative = 0.0;
                priorities
                    .iter()
                    .position(|&p| {
                        cumulative += p;
                        p > 0.0 && mass < cumulative
                    })
                    .unwrap_or(last)
            };
            let mut masses: Vec<f64> = (0..2000)
                .map(|k| total * f64::from(k) / 2000.0 + rng.random_range(0.0..total / 2000.0))
                .collect();
            let expected: Vec<usize> = masses.iter().map(|&mass| scan(mass)).collect();
            assert_eq!(masses.iter().map(|&mass| tree.find(mass)).collect::<Vec<_>>(), expected);
            let mut found = Vec::new();
            tree.find_many(&mut masses, &mut found);
            assert_eq!(found, expected);
            tree.find_many(&mut [0.0, total, total * 2.0], &mut found);
            assert_eq!(found, [scan(0.0), last, last]);
            let mut descending: Vec<f64> = (0..50).map(|k| total * f64::from(50 - k) / 51.0).collect();
            let expected: Vec<usize> = descending.iter().map(|&mass| scan(mass)).collect();
            tree.find_many(&mut descending, &mut found);
            assert_eq!(found, expected, "masses in any order");
            assert_eq!(tree.find(total), last);
            assert_eq!(tree.find(total * 2.0), last);
        }
    }

    /// Each inner node is exactly the sum of its two children after batches of sets in
    /// any order, sorted or not, with repeated indices (the last one wins).
    #[test]
    fn every_sum_tree_node_is_the_sum_of_its_children() {
        // 250 blocks: batches of up to 40 sets recompute the levels above them node by
        // node, then (from where they are an eighth of a level) every node at once.
        const CAPACITY: usize = 4000;
        let mut tree = SumTree::new(CAPACITY);
        let mut priorities = [0.0; CAPACITY];
        let mut rng = rng_from_seed(11);
        for round in 0..200 {
            let mut batch: Vec<(usize, f64)> = (0..round % 41)
                .map(|_| (rng.random_range(0..CAPACITY), rng.random_range(0.0..3.0)))
                .collect();
            if round % 2 == 0 {
                batch.sort_by_key(|&(index, _)| index);
            }
            batch.iter().for_each(|&(index, p)| priorities[index] = p);
            tree.set_many(batch);
            for node in 1..tree.block_leaves {
                assert_eq!(tree.sums[node], tree.sums[2 * node] + tree.sums[2 * node + 1], "node {node}");
            }
            for block in 0..tree.block_leaves {
                let sum =
                    tree.priorities.get(block * BLOCK..(block + 1) * BLOCK).map_or(0.0, |b| b.iter().sum());
                assert_eq!(tree.sums[tree.block_leaves + block], sum, "block {block}");
            }
            assert!(priorities.iter().enumerate().all(|(i, &p)| tree.get(i) == p));
        }
    }

    #[test]
    fn a_tree_of_one_leaf_is_its_own_total() {
        let mut tree = SumTree::new(1);
        tree.set_many([(0, 2.0), (0, 3.0)]);
        assert_eq!((tree.total(), tree.find(1.0)), (3.0, 0));
    }

    /// Sampling frequencies follow p^τ / Σ p^τ (fixed seed, 200k draws).
    #[test]
    fn prioritized_sampling_frequencies_match_priorities() {
        let exponent = 0.7;
        let mut replay = Replay::prioritized(4, 1, exponent, 0.5);
        replay.insert(&batch(&[0.0, 1.0, 2.0, 3.0]));
        let deltas = [1.0, 2.0, 3.0, 4.0];
        replay.update_priorities(&[0, 1, 2, 3], &deltas);
        let powered: Vec<f64> = deltas.iter().map(|d| (f64::from(*d) + 1e-6).powf(exponent)).collect();
        let total: f64 = powered.iter().sum();
        let mut counts = [0u32; 4];
        let mut out = SampledBatch::default();
        let mut rng = rng_from_seed(3);
        for _ in 0..1000 {
            replay.sample(200, &mut rng, &mut out);
            out.indices.iter().for_each(|&i| counts[i] += 1);
        }
        for i in 0..4 {
            let share = f64::from(counts[i]) / 200_000.0;
            assert!(
                (share - powered[i] / total).abs() < 0.005,
                "slot {i}: {share} vs {}",
                powered[i] / total
            );
        }
    }

    #[test]
    fn importance_weights_are_normalised_by_the_batch_maximum() {
        let mut replay = Replay::prioritized(2, 1, 1.0, 0.5);
        replay.insert(&batch(&[0.0, 1.0]));
        replay.update_priorities(&[0, 1], &[1.0 - 1e-6, 3.0 - 1e-6]);
        let mut out = SampledBatch::default();
        replay.sample(64, &mut rng_from_seed(4), &mut out);
        // P = 1/4 and 3/4, N = 2: w = (N P)^-0.5 = sqrt(2) and sqrt(2/3); max is sqrt(2).
        for k in 0..out.len() {
            let expected = if out.indices[k] == 0 { 1.0 } else { (1.0f32 / 3.0).sqrt() };
            assert!((out.weights[k] - expected).abs() < 1e-5, "{} {}", out.indices[k], out.weights[k]);
        }
        assert!(out.indices.contains(&0) && out.indices.contains(&1));
    }

    #[test]
    fn the_vectorisable_pow_is_within_4e_6_of_the_exact_power() {
        let mut worst = (0.0f64, 0.0f32, 0.0f32);
        for k in 0..=14_000 {
            let x = 10f64.powf(-7.0 + f64::from(k) / 1000.0) as f32;
            for y in [-1.0f32, -0.75, -0.5, -0.4, 0.4, 0.6, 0.7, 1.0] {
                let exact = f64::from(x).powf(f64::from(y));
                let relative = ((f64::from(pow(x, y)) - exact) / exact).abs();
                if relative > worst.0 {
                    worst = (relative, x, y);
                }
            }
        }
        assert!(worst.0 < 4e-6, "relative error {:e} at {}^{}", worst.0, worst.1, worst.2);
        assert_eq!(pow(1.0, 0.6), 1.0);
    }

    #[test]
    fn new_transitions_get_the_maximum_priority() {
        let mut replay = Replay::prioritized(4, 1, 1.0, 0.5);
        replay.insert(&batch(&[0.0]));
        assert_eq!(replay.prioritized.as_ref().unwrap().tree.get(0), 1.0);
        replay.update_priorities(&[0], &[5.0]);
        replay.insert(&batch(&[1.0]));
        let per = replay.prioritized.as_ref().unwrap();
        assert!((per.tree.get(1) - (5.0 + 1e-6)).abs() < 1e-12);
    }
}
