//! The approach check inside the UGM search: a candidate whose gripper would collide is
//! refused, the refusals are counted and the best refused one is kept with its reason.
//! Verdicts are cached per candidate: the part's for good (it does not move in its own
//! frame), the cell's until the part's pose changes. Nothing allocates per search.

use crate::collision::approach_check::{ApproachCheck, GraspPlacement};
use crate::collision::obstacles::CellObstacles;
use crate::selection::index::{ranks_above, Admit, Hit, RefusedEntries};
use crate::storage::store::Candidates;
use base::frames::Pose;
use shm_types::Obstacle;

/// Cached verdict: not checked yet.
const UNKNOWN: u8 = 0;
/// Cached verdict: clear.
const CLEAR: u8 = 255;

/// The approach check with a verdict cache over one store's candidates (and over the
/// entries of the index built from them, which the search then skips).
pub struct CollisionCache {
    check: ApproachCheck,
    /// Per candidate: `UNKNOWN`, `CLEAR`, or `Obstacle::Part`'s code.
    part: Vec<u8>,
    /// Per candidate: `UNKNOWN`, `CLEAR`, or the code of the bin or the table, valid while
    /// `cell_epoch` equals `epoch`.
    cell: Vec<u8>,
    cell_epoch: Vec<u32>,
    epoch: u32,
    /// The index entries refused, for the search to skip; forgotten when the part moves.
    refused_entries: RefusedEntries,
}

impl CollisionCache {
    /// A cache for `candidates` checked with `check`.
    pub fn new(check: ApproachCheck, candidates: &Candidates) -> Self {
        let n = candidates.len();
        Self {
            check,
            part: vec![UNKNOWN; n],
            cell: vec![UNKNOWN; n],
            cell_epoch: vec![0; n],
            epoch: 1,
            refused_entries: RefusedEntries::new(n),
        }
    }

    /// Places the cell's obstacles (robot frame) for a part at `robot_from_object`; the
    /// cell's verdicts are checked again from now on.
    pub fn place_obstacles(&mut self, obstacles: &CellObstacles, robot_from_object: &Pose) {
        self.check.place_obstacles(obstacles, robot_from_object);
        self.epoch = self.epoch.wrapping_add(1).max(1);
        self.refused_entries.reset();
    }

    /// What candidate `i` of `candidates` (the store the cache was built for) would hit
    /// on its approach; `None` when it is clear.
    pub fn verdict(&mut self, candidates: &Candidates, i: usize) -> Option<Obstacle> {
        let mut unlimited = u32::MAX;
        self.verdict_within(candidates, i, &mut unlimited).flatten()
    }

    /// [`CollisionCache::verdict`], checking the part or the cell only while `checks_left`
    /// (counted down per check) lasts; `None` when a check was needed and none was left.
    fn verdict_within(
        &mut self,
        candidates: &Candidates,
        i: usize,
        checks_left: &mut u32,
    ) -> Option<Option<Obstacle>> {
        let needs_part = self.part[i] == UNKNOWN;
        let needs_cell = self.cell_epoch[i] != self.epoch;
        if (needs_part || needs_cell) && *checks_left == 0 {
            if !needs_part && self.part[i] != CLEAR {
                return Some(Some(Obstacle::Part));
            }
            return None;
        }
        if needs_part || needs_cell {
            *checks_left -= 1;
        }
        let placement = || GraspPlacement::of_candidate(candidates, i);
        if self.part[i] == UNKNOWN {
            self.part[i] = if self.check.hits_part(&placement()) {
                Obstacle::Part.code() as u8
            } else {
                CLEAR
            };
        }
        if self.part[i] != CLEAR {
            return Some(Some(Obstacle::Part));
        }
        if self.cell_epoch[i] != self.epoch {
            self.cell[i] = self
                .check
                .hits_cell(&placement())
                .map_or(CLEAR, |o| o.code() as u8);
            self.cell_epoch[i] = self.epoch;
        }
        Some(Obstacle::from_code(u32::from(self.cell[i])))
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
            last_pending: false,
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
    /// Whether the last candidate left out was left unchecked (not to be skipped later).
    last_pending: bool,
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
    fn admit(&mut self, hit: &Hit) -> bool {
        match self
            .cache
            .verdict_within(self.candidates, hit.index as usize, &mut self.checks_left)
        {
            Some(None) => true,
            Some(Some(obstacle)) => {
                self.last_pending = false;
                self.note_refused(hit, obstacle);
                false
            }
            None => {
                self.last_pending = true;
                self.pending += 1;
                false
            }
        }
    }

    fn next_open(&mut self, entry: usize, end: usize) -> usize {
        self.cache.refused_entries.next_open(entry, end)
    }

    fn refused(&mut self, entry: usize) {
        if !self.last_pending {
            self.cache.refused_entries.mark(entry);
        }
    }

    fn skipped(&mut self, hit: &Hit) {
        if let Some(obstacle) = self.cache.verdict(self.candidates, hit.index as usize) {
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
