//! The target network's Q-values of the stored transitions' s' (and, for advantage
//! learning, of their s), each computed once per target network. That network changes
//! only at its hard copies (every 1,000 to 14,400 updates in the dissertation's presets)
//! while a transition is sampled several times in between (a memory of 57,600 sampled 256
//! at a time for 14,400 updates: about 64 times), so most rows of a minibatch's target
//! pass, a third of its forward arithmetic, are a lookup (docs/perf/README.md, "The
//! target pass kept").

/// Q-values of the target network by replay slot, each kept while the network it was
/// computed with is the current one and no new transition has taken its slot.
#[derive(Clone, Debug)]
pub(crate) struct TargetCache {
    actions: usize,
    /// The current target network, counted from 1; 0 marks a slot with nothing kept.
    network: u64,
    /// The network each slot's values were computed with.
    computed_with: Vec<u64>,
    /// `slots × actions`.
    q: Vec<f32>,
}

impl TargetCache {
    /// Nothing kept, for `slots` replay slots of `actions` Q-values each.
    pub(crate) fn new(slots: usize, actions: usize) -> Self {
        Self { actions, network: 1, computed_with: vec![0; slots], q: vec![0.0; slots * actions] }
    }

    /// The target network was replaced: nothing kept is its.
    pub(crate) fn target_changed(&mut self) {
        self.network += 1;
    }

    /// A new transition went into `slot`.
    pub(crate) fn overwritten(&mut self, slot: usize) {
        self.computed_with[slot] = 0;
    }

    /// The rows of a minibatch of `slots` whose values are not kept, into `missing`.
    pub(crate) fn missing(&self, slots: &[usize], missing: &mut Vec<usize>) {
        missing.clear();
        missing.extend((0..slots.len()).filter(|&row| self.computed_with[slots[row]] != self.network));
    }

    /// The minibatch's values into `out` (`slots.len() × actions`): the rows of `missing`
    /// (ascending, as [`TargetCache::missing`] gives them) from `computed`, one row each
    /// in that order, which are kept from now on; the other rows from what is kept.
    pub(crate) fn fill(&mut self, slots: &[usize], missing: &[usize], computed: &[f32], out: &mut [f32]) {
        let a = self.actions;
        assert_eq!(computed.len(), missing.len() * a, "one computed row per missing row");
        let mut computed_rows = missing.iter().zip(computed.chunks_exact(a)).peekable();
        for (row, (&slot, out)) in slots.iter().zip(out.chunks_exact_mut(a)).enumerate() {
            let kept = &mut self.q[slot * a..(slot + 1) * a];
            match computed_rows.next_if(|&(&missing_row, _)| missing_row == row) {
                Some((_, values)) => {
                    kept.copy_from_slice(values);
                    self.computed_with[slot] = self.network;
                    out.copy_from_slice(values);
                }
                None => out.copy_from_slice(kept),
            }
        }
        assert!(computed_rows.next().is_none(), "a missing row past the minibatch");
    }
}

/// The target network's Q-values of one side of each minibatch (its s' for every target,
/// its s for advantage learning's correction), kept by slot where the trainer allows:
/// which rows the trainer must compute, then the whole side's values.
#[derive(Clone, Debug)]
pub(crate) struct TargetSide {
    cache: Option<TargetCache>,
    /// The rows of the minibatch the trainer computes.
    pub(crate) rows: Vec<usize>,
    /// `batch × actions`, every row's values once [`TargetSide::fill`] has run.
    pub(crate) values: Vec<f32>,
}

impl TargetSide {
    /// A side of minibatches of `batch` rows from a memory of `slots`, kept by slot if `keep`.
    pub(crate) fn new(keep: bool, slots: usize, batch: usize, actions: usize) -> Self {
        Self {
            cache: keep.then(|| TargetCache::new(slots, actions)),
            rows: Vec::with_capacity(batch),
            values: vec![0.0; batch * actions],
        }
    }

    /// Sets [`TargetSide::rows`] to the rows of a minibatch of `slots` the trainer must
    /// compute: those not kept, or all of them.
    pub(crate) fn choose_rows(&mut self, slots: &[usize]) {
        match &self.cache {
            Some(cache) => cache.missing(slots, &mut self.rows),
            None => {
                self.rows.clear();
                self.rows.extend(0..slots.len());
            }
        }
    }

    /// [`TargetSide::values`] from the trainer's `computed` rows and what is kept.
    pub(crate) fn fill(&mut self, slots: &[usize], computed: &[f32]) {
        match &mut self.cache {
            Some(cache) => cache.fill(slots, &self.rows, computed, &mut self.values),
            None => self.values.copy_from_slice(computed),
        }
    }

    /// A new transition went into `slot`.
    pub(crate) fn overwritten(&mut self, slot: usize) {
        if let Some(cache) = &mut self.cache {
            cache.overwritten(slot);
        }
    }

    /// The target network was replaced.
    pub(crate) fn target_changed(&mut self) {
        if let Some(cache) = &mut self.cache {
            cache.target_changed();
        }
    }

    /// Whether values are kept between minibatches.
    #[cfg(test)]
    pub(crate) fn keeps(&self) -> bool {
        self.cache.is_some()
    }

    /// Keeps nothing from now on (the tests' reference).
    #[cfg(test)]
    pub(crate) fn keep_nothing(&mut self) {
        self.cache = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Missing rows are those never computed, overwritten since, or computed with an
    /// earlier target network; a row once filled is read back until one of those.
    #[test]
    fn values_are_kept_until_the_slot_or_the_network_changes() {
        let mut cache = TargetCache::new(4, 2);
        let mut missing = Vec::new();
        let slots = [2, 0, 2];
        cache.missing(&slots, &mut missing);
        assert_eq!(missing, [0, 1, 2], "nothing is kept at first; a slot sampled twice is missing twice");
        let mut out = vec![0.0; 6];
        cache.fill(&slots, &missing, &[1.0, 2.0, 3.0, 4.0, 1.0, 2.0], &mut out);
        assert_eq!(out, [1.0, 2.0, 3.0, 4.0, 1.0, 2.0]);

        let slots = [0, 1, 2];
        cache.missing(&slots, &mut missing);
        assert_eq!(missing, [1]);
        cache.fill(&slots, &missing, &[5.0, 6.0], &mut out);
        assert_eq!(out, [3.0, 4.0, 5.0, 6.0, 1.0, 2.0], "rows 0 and 2 from what was kept");

        cache.overwritten(2);
        cache.missing(&slots, &mut missing);
        assert_eq!(missing, [2]);
        cache.fill(&slots, &missing, &[7.0, 8.0], &mut out);
        assert_eq!(out, [3.0, 4.0, 5.0, 6.0, 7.0, 8.0]);

        cache.target_changed();
        cache.missing(&slots, &mut missing);
        assert_eq!(missing, [0, 1, 2]);
    }

    #[test]
    #[should_panic(expected = "one computed row per missing row")]
    fn computed_rows_must_match_the_missing_ones() {
        let mut cache = TargetCache::new(2, 1);
        cache.fill(&[0, 1], &[0, 1], &[1.0], &mut [0.0; 2]);
    }
}
