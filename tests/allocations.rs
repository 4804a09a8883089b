//! A counting global allocator checks the hot loops: the driver's decode + solve and the
//! selector's receive + re-score allocate nothing per sample, with real iceoryx2 ports.
//! iceoryx2 0.10 itself allocates one reference count (`Rc::new` in
//! `ChunkMutSharedState::new`) per loaned sample; the second test pins that exact figure
//! so that an upgrade that removes it (or a change that adds more) is noticed.

mod common;

use drivers::PenProfile;
use drivers::PenTracker;
use drivers::SolverConfig;
use drivers::StationSet;
use drivers::{PenSimulator, SimConfig};
use pinpoint::cell::Cell;
use pinpoint::ipc::{self, Inbox, Outbox};
use pinpoint::pen_input::pen_sample;
use pinpoint::selector::Selector;
use pinpoint_ipc::ServiceNames;
use shm_types::{GraspPreview, PenSample};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell as StdCell;

struct Counting;

thread_local! {
    static ALLOCATIONS: StdCell<u64> = const { StdCell::new(0) };
}

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCATIONS.with(|c| c.get())
}

/// Simulated deck bytes, one chunk per rotor turn.
fn turns(n: u64) -> Vec<Vec<u8>> {
    let profile = PenProfile::lighthouse_deck();
    let mut sim = PenSimulator::new(SimConfig {
        angle_noise_rad: 1e-4,
        ..SimConfig::clean(StationSet::demo(), profile.clone())
    });
    let cell = Cell::demo();
    let path = pinpoint::pen_player::demo_path(&cell, false);
    (0..n)
        .map(|i| {
            let t_ns = 100_000_000 + i * 8_333_333;
            let mut bytes = Vec::new();
            sim.emit(
                t_ns,
                &path.tracker_from_pen(t_ns as f64 * 1e-9, &profile.tip_in_pen),
                &mut bytes,
            );
            bytes
        })
        .collect()
}

#[test]
fn driver_and_selector_loops_allocate_nothing_per_sample() {
    let prefix = common::unique_prefix("alloc");
    let dir = common::temp_dir("alloc");
    let store = grasp::CandidateStore::read(&common::bundled_store(&dir)).unwrap();
    let names = ServiceNames::new(&prefix);
    let node = ipc::node("alloc-test").unwrap();
    let pen_out = Outbox::<PenSample>::open(&node, &names.pen).unwrap();
    let pen_in = Inbox::<PenSample>::open(&node, &names.pen).unwrap();
    let preview_out = Outbox::<GraspPreview>::open(&node, &names.preview).unwrap();
    let preview_in = Inbox::<GraspPreview>::open(&node, &names.preview).unwrap();
    let stations = StationSet::demo();
    let mut tracker = PenTracker::new(
        PenProfile::lighthouse_deck(),
        &stations,
        SolverConfig::default(),
    );
    // The demo's cell with its bin and table, and the part's mesh: the approach check runs
    // inside the re-score, cached per candidate.
    let mesh = grasp::Mesh::parse_obj(
        pinpoint::parts::BUNDLED_TEST_BLOCK_OBJ,
        "test_block.obj",
        1.0,
    )
    .unwrap();
    let cell = Cell::demo_with_bin();
    let check = grasp::ApproachCheck::new(&mesh, &cell.gripper, &cell.gripper.tool, 0.1).unwrap();
    // The sweep that checks every candidate ahead runs on its own thread meanwhile, and
    // allocates nothing either (the counter is the process's).
    let mut selector = Selector::new(store, cell)
        .with_collisions_swept(check)
        .unwrap();
    let chunks = turns(1200);
    let mut preview = GraspPreview::default();
    let (mut seq, mut previews, mut good, mut refusing) = (0u64, 0u64, 0u64, 0u64);
    // Allocations of: decode + solve, loaned sends, event drain, re-score, receive.
    let mut stage = [0u64; 6];
    let (mut seq_before, mut previews_before) = (0, 0);
    for (i, bytes) in chunks.iter().enumerate() {
        if i == 200 {
            // After warm-up (ports connected, first OOTX frames in), count from here.
            stage = [0; 6];
            (seq_before, previews_before) = (seq, previews);
        }
        let a = allocations();
        let mut samples = [PenSample::default(); 4];
        let mut n = 0;
        tracker.feed(bytes, i as u64, |tracked| {
            samples[n] = pen_sample(seq, tracked);
            n += 1;
            seq += 1;
        });
        let b = allocations();
        stage[0] += b - a;
        for sample in &samples[..n] {
            pen_out.send(sample).unwrap();
        }
        let c = allocations();
        stage[1] += c - b;
        pen_in.clear_events();
        let d = allocations();
        stage[2] += d - c;
        while let Some(sample) = pen_in.receive().unwrap() {
            let e = allocations();
            selector.on_pen_sample(&sample, 0, &mut preview);
            let f = allocations();
            stage[3] += f - e;
            preview_out.send(&preview).unwrap();
            stage[4] += allocations() - f;
        }
        let g = allocations();
        preview_in.clear_events();
        while let Some(p) = preview_in.receive().unwrap() {
            previews += 1;
            good += u64::from(p.best.ugm > 0.5);
            refusing += u64::from(p.refusal != 0);
        }
        stage[5] += allocations() - g;
    }
    let sent = (seq - seq_before) + (previews - previews_before);
    assert_eq!(stage[0], 0, "decode + solve allocated");
    assert_eq!(stage[2] + stage[5], 0, "receive allocated");
    assert_eq!(stage[3], 0, "re-score allocated");
    assert_eq!(
        stage[1] + stage[4],
        sent,
        "iceoryx2 0.10: exactly one Rc per loaned sample"
    );
    // A real deck's frames lose the few blocks in which no frame has a channel (~2 % of
    // turns); every pen sample that came out is answered.
    assert_eq!(previews, seq, "every sample went through");
    assert!(seq >= 1200 * 97 / 100, "{seq} samples of 1200 turns");
    assert!(good > 1100, "and produced real grasps: {good}");
    // The pen passes over the end by the bin's wall, where the best grasps are refused.
    assert!(
        refusing > 50,
        "the approach check refused a better grasp in {refusing} previews"
    );
}

#[test]
fn iceoryx2_allocates_only_in_loan() {
    use iceoryx2::prelude::*;
    let node = NodeBuilder::new().create::<ipc::Service>().unwrap();
    let name = ServiceName::new(&common::unique_prefix("which")).unwrap();
    let svc = node
        .service_builder(&name)
        .publish_subscribe::<PenSample>()
        .open_or_create()
        .unwrap();
    let publisher = svc
        .publisher_builder()
        .backpressure_strategy(BackpressureStrategy::DiscardData)
        .create()
        .unwrap();
    let subscriber = svc.subscriber_builder().create().unwrap();
    let ev = node
        .service_builder(&name)
        .event()
        .open_or_create()
        .unwrap();
    let notifier = ev.notifier_builder().create().unwrap();
    let listener = ev.listener_builder().create().unwrap();
    let mut t = [0u64; 5];
    for i in 0..1100 {
        let a = allocations();
        let sample = publisher.loan_uninit().unwrap();
        let b = allocations();
        let sample = sample.write_payload(PenSample::default());
        let c = allocations();
        sample.send().unwrap();
        let d = allocations();
        notifier.notify().unwrap();
        let e = allocations();
        let _ = listener.try_wait(|_| {});
        while subscriber.receive().unwrap().is_some() {}
        let f = allocations();
        if i >= 100 {
            for (k, v) in [b - a, c - b, d - c, e - d, f - e].into_iter().enumerate() {
                t[k] += v;
            }
        }
    }
    assert_eq!(
        t,
        [1000, 0, 0, 0, 0],
        "allocations of loan, write, send, notify, receive per 1000"
    );
}
