//! The approach check inside the UGM search: a candidate whose gripper would collide is
//! refused, the refusals are counted and the best refused one is kept with its reason.
//! Verdicts are cached per index entry (the order the search visits them in, so the cache
//! is read in step with the index): the part's for good (it does not move in its own
//! frame), the cell's until the part's pose changes. Nothing allocates per search.

use crate::collision::approach_check::{ApproachCheck, GraspPlacement};
use crate::collision::obstacles::CellObstacles;
use crate::selection::index::{ranks_above, Admit, Hit, RefusedEntries};
use crate::selection::verdicts::{VerdictSweep, Verdicts};
use crate::storage::store::{CandidateStore, Candidates};
use base::frames::Pose;
use shm_types::Obstacle;
use std::sync::Arc;

/// The approach check with its verdicts over the entries of one candidate index (and the
/// entries refused, which the search then skips), optionally filled ahead by a
/// [`VerdictSweep`].
pub struct CollisionCache {
    check: ApproachCheck,
    verdicts: Arc<Verdicts>,
    /// The index entries refused, for the search to skip; forgotten when the part moves.
    refused_entries: RefusedEntries,
    sweep: Option<VerdictSweep>,
}

impl CollisionCache {
    /// A cache for a search over `entries` entries (the candidate index's length, which is
    /// the store's candidate count), checked with `check` as the search asks.
    pub fn new(check: ApproachCheck, entries: usize) -> Self {
        Self {
            check,
            verdicts: Arc::new(Verdicts::new(entries)),
            refused_entries: RefusedEntries::new(entries),
            sweep: None,
        }
    }

    /// The same cache with a background thread checking every entry ahead of the search
    /// (`obstacles` placed for `robot_from_object`, as [`CollisionCache::place_obstacles`]
    /// is told later); entry `e` of the index is candidate `candidate_of_entry[e]` of
    /// `store`.
    pub fn with_sweep(
        mut self,
        obstacles: &CellObstacles,
        robot_from_object: &Pose,
        store: Arc<CandidateStore>,
        candidate_of_entry: Arc<[u32]>,
    ) -> std::io::Result<Self> {
        self.check.place_obstacles(obstacles, robot_from_object);
        self.sweep = Some(VerdictSweep::start(
            Arc::clone(&self.verdicts),
            self.check.clone(),
            *obstacles,
            *robot_from_object,
            store,
            candidate_of_entry,
        )?);
        Ok(self)
    }

    /// Whether the sweep has checked every entry for the part's current pose (false
    /// without a sweep).
    pub fn complete(&self) -> bool {
        self.sweep.as_ref().is_some_and(VerdictSweep::complete)
    }

    /// Places the cell's obstacles (robot frame) for a part at `robot_from_object`; the
    /// cell's verdicts are checked again from now on.
    pub fn place_obstacles(&mut self, obstacles: &CellObstacles, robot_from_object: &Pose) {
        self.check.place_obstacles(obstacles, robot_from_object);
        let epoch = self.verdicts.next_epoch();
        self.refused_entries.reset();
        if let Some(sweep) = &self.sweep {
            sweep.moved(epoch, robot_from_object);
        }
    }

    /// What candidate `i` of `candidates`, at index entry `entry`, would hit on its
    /// approach; `None` when it is clear.
    pub fn verdict(&mut self, candidates: &Candidates, i: usize, entry: usize) -> Option<Obstacle> {
        let mut unlimited = u32::MAX;
        self.verdict_within(candidates, i, entry, &mut unlimited)
            .flatten()
    }

    /// [`CollisionCache::verdict`], checking the part or the cell only while `checks_left`
    /// (counted down per check) lasts; `None` when a check was needed and none was left.
    fn verdict_within(
        &mut self,
        candidates: &Candidates,
        i: usize,
        entry: usize,
        checks_left: &mut u32,
    ) -> Option<Option<Obstacle>> {
        let epoch = self.verdicts.epoch();
        let mut slot = self.verdicts.load(entry);
        if slot.needs_check(epoch) {
            if *checks_left == 0 {
                return None;
            }
            *checks_left -= 1;
            let placement = GraspPlacement::of_candidate(candidates, i);
            slot = self.verdicts.fill(&self.check, &placement, entry, epoch);
        }
        Some(slot.obstacle())
    }

    /// What a grasp that is no stored candidate (a symmetric copy) would hit on its
    /// approach, checked now and not cached.
    pub fn check_placement(&self, placement: &GraspPlacement) -> Option<Obstacle> {
        self.check.check(placement)
    }

    /// A filter for one search over `candidates` that checks at most `max_new_checks`
    /// candidates not in the cache yet: the search's time stays bounded however many
    /// candidates near the tip are refused, and the candidates left unchecked are checked
    /// by the next searches.
    pub fn filter<'a>(
        &'a mut self,
        candidates: &'a Candidates,
        max_new_checks: u32,
    ) -> RefusalFilter<'a> {
        RefusalFilter {
            cache: self,
            candidates,
            checks_left: max_new_checks,
            refused: 0,
            pending: 0,
            best_refused: None,
        }
    }
}

/// The [`Admit`] of one search: admits the candidates whose approach is clear.
pub struct RefusalFilter<'a> {
    cache: &'a mut CollisionCache,
    candidates: &'a Candidates,
    checks_left: u32,
    /// Candidates left out unchecked because the search's checks ran out.
    pub pending: u32,
    /// Refused candidates this search met: each asked about and refused, and each run of
    /// known-refused index entries skipped, counted once by its first entry.
    pub refused: u32,
    /// The best-ranked (highest UGM, then lowest index) refused candidate among those this
    /// search met, and what it would hit.
    pub best_refused: Option<(Hit, Obstacle)>,
}

impl Admit for RefusalFilter<'_> {
    fn admit(&mut self, hit: &Hit, entry: usize) -> bool {
        match self.cache.verdict_within(
            self.candidates,
            hit.index as usize,
            entry,
            &mut self.checks_left,
        ) {
            Some(None) => true,
            Some(Some(obstacle)) => {
                // Refused for as long as the part stays where it is: later searches skip it.
                self.cache.refused_entries.mark(entry);
                self.note_refused(hit, obstacle);
                false
            }
            // Unchecked, not refused: asked about again by the next search.
            None => {
                self.pending += 1;
                false
            }
        }
    }

    fn next_open(&mut self, entry: usize, end: usize) -> usize {
        self.cache.refused_entries.next_open(entry, end)
    }

    fn skipped(&mut self, hit: &Hit, entry: usize) {
        if let Some(obstacle) = self
            .cache
            .verdict(self.candidates, hit.index as usize, entry)
        {
            self.note_refused(hit, obstacle);
        }
    }
}

impl RefusalFilter<'_> {
    fn note_refused(&mut self, hit: &Hit, obstacle: Obstacle) {
        self.refused += 1;
        if self
            .best_refused
            .as_ref()
            .is_none_or(|(best, _)| ranks_above(hit, best))
        {
            self.best_refused = Some((*hit, obstacle));
        }
    }
}
