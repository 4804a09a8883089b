//! The approach check's verdicts, one per index entry, shared between the selector's
//! search and a background sweep that checks every entry ahead of the pen
//! ([`VerdictSweep`]). A verdict is one `u64`: the part's (for good), the cell's and the
//! epoch (the part's pose) the cell's belongs to; both sides store with compare-and-swap, so
//! neither ever waits for the other and a stale verdict is only ever checked again.

use crate::collision::approach_check::{ApproachCheck, GraspPlacement};
use crate::collision::obstacles::CellObstacles;
use crate::storage::store::CandidateStore;
use base::frames::Pose;
use shm_types::Obstacle;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

/// A verdict not checked yet.
pub(crate) const UNKNOWN: u8 = 0;
/// A clear verdict.
pub(crate) const CLEAR: u8 = 255;

/// One entry's verdicts, unpacked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Slot {
    /// `UNKNOWN`, `CLEAR`, or `Obstacle::Part`'s code.
    pub(crate) part: u8,
    /// `UNKNOWN`, `CLEAR`, or the bin's or the table's code, valid for `epoch`.
    pub(crate) cell: u8,
    /// The part pose the cell's verdict was checked for.
    pub(crate) epoch: u32,
}

impl Slot {
    /// Whether a check is still needed for `epoch`: the part's verdict unknown, or the
    /// part clear and the cell's of another epoch.
    pub(crate) fn needs_check(&self, epoch: u32) -> bool {
        self.part == UNKNOWN || (self.part == CLEAR && self.epoch != epoch)
    }

    /// What the entry hits: the part, or the cell's verdict (`None` when clear).
    pub(crate) fn obstacle(&self) -> Option<Obstacle> {
        if self.part != CLEAR {
            Some(Obstacle::Part)
        } else {
            Obstacle::from_code(u32::from(self.cell))
        }
    }

    fn pack(self) -> u64 {
        u64::from(self.part) | u64::from(self.cell) << 8 | u64::from(self.epoch) << 32
    }

    fn unpack(v: u64) -> Self {
        Self {
            part: v as u8,
            cell: (v >> 8) as u8,
            epoch: (v >> 32) as u32,
        }
    }
}

/// The verdicts of every index entry.
pub(crate) struct Verdicts {
    slots: Vec<AtomicU64>,
    /// The current epoch (part pose), from 1.
    epoch: AtomicU32,
}

impl Verdicts {
    pub(crate) fn new(entries: usize) -> Self {
        Self {
            slots: (0..entries).map(|_| AtomicU64::new(0)).collect(),
            epoch: AtomicU32::new(1),
        }
    }

    pub(crate) fn epoch(&self) -> u32 {
        self.epoch.load(Ordering::Acquire)
    }

    /// Starts a new epoch (the part moved); returns it.
    pub(crate) fn next_epoch(&self) -> u32 {
        let next = self.epoch().wrapping_add(1).max(1);
        self.epoch.store(next, Ordering::Release);
        next
    }

    pub(crate) fn load(&self, entry: usize) -> Slot {
        Slot::unpack(self.slots[entry].load(Ordering::Relaxed))
    }

    /// Stores `slot` for `entry` unless the entry changed since it read `was`.
    fn store(&self, entry: usize, was: Slot, slot: Slot) {
        let _ = self.slots[entry].compare_exchange(
            was.pack(),
            slot.pack(),
            Ordering::Relaxed,
            Ordering::Relaxed,
        );
    }

    /// Checks what `entry` lacks for `epoch` with `check` and stores it; returns the
    /// verdicts.
    pub(crate) fn fill(
        &self,
        check: &ApproachCheck,
        placement: &GraspPlacement,
        entry: usize,
        epoch: u32,
    ) -> Slot {
        let was = self.load(entry);
        let mut slot = was;
        if slot.part == UNKNOWN {
            slot.part = if check.hits_part(placement) {
                Obstacle::Part.code() as u8
            } else {
                CLEAR
            };
        }
        if slot.part == CLEAR && slot.epoch != epoch {
            slot.cell = check.hits_cell(placement).map_or(CLEAR, |o| o.code() as u8);
            slot.epoch = epoch;
        }
        if slot != was {
            self.store(entry, was, slot);
        }
        slot
    }
}

/// What the sweep is told when the part moves.
#[derive(Debug, Clone, Copy)]
struct Placement {
    epoch: u32,
    robot_from_object: Pose,
}

/// State shared with the sweep's thread.
struct SweepShared {
    verdicts: Arc<Verdicts>,
    latest: Mutex<Placement>,
    stop: AtomicBool,
    /// The epoch every entry has been checked for (0 while none).
    complete_epoch: AtomicU32,
}

/// A background thread that checks every index entry's approach, the part's verdict once
/// and the cell's again whenever the part moves, so that the search mostly reads verdicts
/// instead of computing them; stopped when dropped.
pub struct VerdictSweep {
    shared: Arc<SweepShared>,
    thread: Option<std::thread::JoinHandle<()>>,
}

/// Entries the sweep checks between looks at the part's pose.
const SWEEP_CHUNK: usize = 256;

impl VerdictSweep {
    /// Starts the sweep over the entries of an index whose entry `e` is candidate
    /// `candidate_of_entry[e]` of `store`, with its own copy of `check` and the cell's
    /// `obstacles` placed for `robot_from_object`.
    pub(crate) fn start(
        verdicts: Arc<Verdicts>,
        mut check: ApproachCheck,
        obstacles: CellObstacles,
        robot_from_object: Pose,
        store: Arc<CandidateStore>,
        candidate_of_entry: Arc<[u32]>,
    ) -> std::io::Result<Self> {
        let shared = Arc::new(SweepShared {
            latest: Mutex::new(Placement {
                epoch: verdicts.epoch(),
                robot_from_object,
            }),
            verdicts,
            stop: AtomicBool::new(false),
            complete_epoch: AtomicU32::new(0),
        });
        let worker = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name("pinpoint-verdicts".into())
            .spawn(move || {
                let mut placed = Placement {
                    epoch: 0,
                    robot_from_object: Pose::identity(),
                };
                let mut next = 0usize;
                let entries = candidate_of_entry.len();
                while !worker.stop.load(Ordering::Relaxed) {
                    let latest = worker.latest.lock().map(|p| *p).unwrap_or(placed);
                    if latest.epoch != placed.epoch {
                        check.place_obstacles(&obstacles, &latest.robot_from_object);
                        placed = latest;
                        next = 0;
                    }
                    if next >= entries {
                        worker.complete_epoch.store(placed.epoch, Ordering::Release);
                        std::thread::park_timeout(std::time::Duration::from_millis(50));
                        continue;
                    }
                    let end = (next + SWEEP_CHUNK).min(entries);
                    for entry in next..end {
                        let i = candidate_of_entry[entry] as usize;
                        let slot = worker.verdicts.load(entry);
                        if slot.needs_check(placed.epoch) {
                            let placement = GraspPlacement::of_candidate(&store.candidates, i);
                            worker
                                .verdicts
                                .fill(&check, &placement, entry, placed.epoch);
                        }
                    }
                    next = end;
                }
            })?;
        Ok(Self {
            shared,
            thread: Some(thread),
        })
    }

    /// Tells the sweep the part is now at `robot_from_object` (epoch `epoch`); it starts over.
    pub(crate) fn moved(&self, epoch: u32, robot_from_object: &Pose) {
        if let Ok(mut latest) = self.shared.latest.lock() {
            *latest = Placement {
                epoch,
                robot_from_object: *robot_from_object,
            };
        }
        if let Some(thread) = &self.thread {
            thread.thread().unpark();
        }
    }

    /// Whether every entry has been checked for the current epoch.
    pub fn complete(&self) -> bool {
        self.shared.complete_epoch.load(Ordering::Acquire) == self.shared.verdicts.epoch()
    }
}

impl Drop for VerdictSweep {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            thread.thread().unpark();
            let _ = thread.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slot_packs_into_one_word_and_back() {
        let slot = Slot {
            part: CLEAR,
            cell: Obstacle::Bin.code() as u8,
            epoch: 0xdead_beef,
        };
        assert_eq!(Slot::unpack(slot.pack()), slot);
        assert_eq!(
            Slot::unpack(0),
            Slot {
                part: UNKNOWN,
                cell: 0,
                epoch: 0
            }
        );
    }
}
