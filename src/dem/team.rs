//! Executors for the step's parallel phases. A phase is a number of tasks (fixed chunks of
//! pairs or parts of the balls); each task writes only its own part of the arrays, so the
//! result does not depend on which thread runs a task, nor on the executor.
//!
//! Why a team of our own: on the 1 mm system a step takes ~300 µs and has three parallel
//! phases. With rayon's pool an idle worker sleeps after ~32 `sched_yield` rounds, so it
//! was asleep at most phase starts (~1,500 voluntary context switches per second, the
//! first phase of each step lopsided, docs/performance.md). A [`Team`] keeps its helpers
//! for the whole run: between phases they spin, then yield, and only park after
//! [`PARK_AFTER`] without work. A helper that is not running when a phase starts simply
//! claims no task: the phase never waits for a thread that has not begun one of its tasks.
//! Inside a sweep, where the threads are shared with other conditions, the step uses
//! rayon's work stealing instead ([`Exec::Rayon`]).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::cell::UnsafeCell;
use std::marker::PhantomData;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long a helper spins (then yields) without work before it parks: longer than the
/// serial gaps of a step (recorder, list build), far shorter than a checkpoint write.
pub const PARK_AFTER: Duration = Duration::from_millis(2);

/// Busy-spin this long before yielding the core (one list-build gap is ~0.1–1 ms).
const SPIN_FOR: Duration = Duration::from_micros(50);

/// Where a parallel phase runs.
#[derive(Clone, Copy)]
pub enum Exec<'a> {
    /// In the calling thread, task by task.
    Serial,
    /// On the current rayon pool (work stealing; threads shared with other work).
    Rayon,
    /// On a team of dedicated threads (the caller is one of them).
    Team(&'a Team),
}

impl Exec<'_> {
    /// Run `f(0)`, …, `f(n - 1)`, each exactly once, and return when all have finished.
    /// A panic in a task is re-raised here.
    pub fn for_each(&self, n: usize, f: impl Fn(usize) + Sync) {
        match self {
            Exec::Serial => (0..n).for_each(f),
            Exec::Rayon => (0..n).into_par_iter().for_each(&f),
            Exec::Team(t) => t.run(n, &f),
        }
    }

    /// Whether phases may run on several threads (the parallel force path's layout).
    pub fn is_parallel(&self) -> bool {
        !matches!(self, Exec::Serial)
    }

    /// Run `f(i, part i of parts)` for i in 0..n, each exactly once: the safe way for a
    /// phase's tasks to write disjoint parts of arrays ([`Split`]).
    #[inline]
    pub fn for_each_part<'a, S: Split<'a>>(
        &self,
        n: usize,
        parts: &S,
        f: impl Fn(usize, S::Part) + Sync,
    ) {
        self.for_each(n, |i| {
            // SAFETY: `for_each` runs every index once, so part i is taken once.
            f(i, unsafe { parts.part(i) })
        });
    }
}

/// Arrays that split into disjoint mutable parts by task index: a [`Parts`], a tuple of
/// them, or a struct of them declared with [`split_struct!`]. Tasks get their parts only
/// through [`Exec::for_each_part`], so `unsafe` stays in this file.
///
/// # Safety
/// An implementation must hand out parts of distinct indices that do not alias, and
/// stay `Sync`: `part` may then be called once per index, from any thread.
pub unsafe trait Split<'a>: Sync {
    type Part;
    /// Part `i`.
    ///
    /// # Safety
    /// Once per index while `self` lives (what [`Exec::for_each_part`] does).
    unsafe fn part(&self, i: usize) -> Self::Part;
}

// SAFETY: `Parts::get` hands out disjoint ranges for distinct indices.
unsafe impl<'a, T: Send> Split<'a> for Parts<'a, T> {
    type Part = &'a mut [T];
    #[inline(always)]
    unsafe fn part(&self, i: usize) -> &'a mut [T] {
        // SAFETY: the caller takes index i once (the trait's contract).
        unsafe { self.get(i) }
    }
}

macro_rules! split_tuple {
    ($($t:ident $k:tt),+) => {
        // SAFETY: part i of a tuple is part i of each member; members are distinct
        // arrays, each disjoint across indices.
        unsafe impl<'a, $($t: Split<'a>),+> Split<'a> for ($($t,)+) {
            type Part = ($($t::Part,)+);
            #[inline(always)]
            unsafe fn part(&self, i: usize) -> Self::Part {
                // SAFETY: the caller takes index i once, so each member's part i once.
                unsafe { ($(self.$k.part(i),)+) }
            }
        }
    };
}
split_tuple!(A 0);
split_tuple!(A 0, B 1);
split_tuple!(A 0, B 1, C 2);
split_tuple!(A 0, B 1, C 2, D 3);
split_tuple!(A 0, B 1, C 2, D 3, E 4);

/// Declares a struct whose fields are [`Split`]s and its `Split` impl, whose part `i` is
/// the struct `$out` of every field's part `i` (field names alike). Keeps the one
/// `unsafe impl` of such bundles here, with the argument for it.
macro_rules! split_struct {
    ($(#[$m:meta])* $vis:vis struct $name:ident<$a:lifetime> => $out:ident { $($f:ident : $t:ty),+ $(,)? }) => {
        $(#[$m])*
        $vis struct $name<$a> {
            $($f: $t),+
        }
        // SAFETY: part i of the struct is part i of each field; the fields are distinct
        // arrays, each a `Split` disjoint across indices.
        unsafe impl<$a> $crate::dem::team::Split<$a> for $name<$a> {
            type Part = $out<$a>;
            #[inline(always)]
            unsafe fn part(&self, i: usize) -> $out<$a> {
                // SAFETY: the caller takes index i once, so each field's part i once.
                unsafe { $out { $($f: $crate::dem::team::Split::part(&self.$f, i)),+ } }
            }
        }
    };
}
pub(crate) use split_struct;

/// A slice handed out in fixed parts of `part` elements (the last may be shorter) to the
/// tasks of one phase: task c takes part c.
pub struct Parts<'a, T> {
    ptr: *mut T,
    len: usize,
    part: usize,
    _borrow: PhantomData<&'a mut [T]>,
}

// SAFETY: a `Parts` hands out disjoint `&mut [T]` (see `Parts::get`), which is sound to
// send between threads when `T: Send`.
unsafe impl<T: Send> Sync for Parts<'_, T> {}
unsafe impl<T: Send> Send for Parts<'_, T> {}

impl<'a, T> Parts<'a, T> {
    pub fn new(s: &'a mut [T], part: usize) -> Self {
        assert!(part > 0, "Parts: part length must be > 0");
        Parts {
            ptr: s.as_mut_ptr(),
            len: s.len(),
            part,
            _borrow: PhantomData,
        }
    }

    /// Number of parts.
    pub fn count(&self) -> usize {
        self.len.div_ceil(self.part)
    }

    /// Part `c` (empty past the end).
    ///
    /// # Safety
    /// No other borrow of part `c` of this `Parts` may be alive: call it once per task,
    /// for the task's own index (an executor runs each index once).
    #[allow(clippy::mut_from_ref)]
    unsafe fn get(&self, c: usize) -> &'a mut [T] {
        let lo = (c * self.part).min(self.len);
        let hi = (lo + self.part).min(self.len);
        // SAFETY: lo..hi lies inside the borrowed slice; exclusivity is the caller's
        // contract above.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(lo), hi - lo) }
    }
}

/// Largest of non-negative, non-NaN f64 values reduced across tasks (their bit patterns
/// order as the values do), exact in any order.
pub struct MaxF64(AtomicU64);

impl MaxF64 {
    pub fn new() -> Self {
        MaxF64(AtomicU64::new(0))
    }
    /// Add `x` (a NaN or a negative value is ignored, as the serial `if b > a` fold does
    /// from its zero start).
    pub fn add(&self, x: f64) {
        if x > 0.0 {
            self.0.fetch_max(x.to_bits(), Ordering::Relaxed);
        }
    }
    pub fn get(&self) -> f64 {
        f64::from_bits(self.0.load(Ordering::Relaxed))
    }
}

impl Default for MaxF64 {
    fn default() -> Self {
        Self::new()
    }
}

/// Phase hand-offs (the team's owner publishes a phase, a helper sees it) counted by
/// latency in powers of two of nanoseconds: `counts[k]` holds latencies in
/// [2^(k-1), 2^k) ns (k = 0: under 1 ns; the last bucket: everything longer).
///
/// Why: it is the cross-core latency as the run itself meets it, phase by phase. On the
/// shared 2-core test host the two virtual CPUs are sometimes placed close together
/// (a 60–90 ns round trip between them) and sometimes far apart (330–400 ns), and this
/// changes every few seconds; in the far placement every stage of a 2-thread step is
/// slower (docs/performance.md). The median hand-off tells the two apart: ~180–360 ns
/// close, ~1,400 ns far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Handoffs {
    pub counts: [u64; HANDOFF_BUCKETS],
}

/// Buckets of [`Handoffs`]: up to ~4 ms.
pub const HANDOFF_BUCKETS: usize = 23;

impl Handoffs {
    /// Add other counts to these.
    pub fn add(&mut self, o: &Handoffs) {
        for (a, b) in self.counts.iter_mut().zip(&o.counts) {
            *a += b;
        }
    }

    /// Hand-offs counted.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// The median latency, ns: the geometric middle of the bucket that holds it (bucket
    /// resolution, a factor of 2); `None` without hand-offs (one thread, serial path).
    pub fn median_ns(&self) -> Option<f64> {
        let n = self.total();
        let mut seen = 0;
        for (k, &c) in self.counts.iter().enumerate() {
            seen += c;
            if c > 0 && 2 * seen >= n {
                return Some(if k == 0 {
                    0.5
                } else {
                    (1u64 << (k - 1)) as f64 * std::f64::consts::SQRT_2
                });
            }
        }
        None
    }
}

/// Bucket of a latency of `ns` nanoseconds.
fn handoff_bucket(ns: u64) -> usize {
    ((u64::BITS - ns.leading_zeros()) as usize).min(HANDOFF_BUCKETS - 1)
}

/// The task of the current phase, lifetime erased: valid while the phase runs.
type Job = *const (dyn Fn(usize) + Sync);

/// Bits of a slot word: phase number (24) | first unclaimed task (20) | end (20).
const IDX_BITS: u32 = 20;
const MAX_TASKS: usize = (1 << IDX_BITS) - 1;
const PHASE_MASK: u64 = (1 << 24) - 1;

/// A value alone on its cache line(s): each thread's slot is written mostly by its owner,
/// the finished count by every thread at the end of a task.
#[repr(align(128))]
struct Line<T>(T);

impl<T> std::ops::Deref for Line<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.0
    }
}

fn pack(phase: u64, lo: usize, hi: usize) -> u64 {
    (phase << (2 * IDX_BITS)) | ((lo as u64) << IDX_BITS) | hi as u64
}

fn unpack(w: u64) -> (u64, usize, usize) {
    let mask = (1u64 << IDX_BITS) - 1;
    (
        w >> (2 * IDX_BITS),
        ((w >> IDX_BITS) & mask) as usize,
        (w & mask) as usize,
    )
}

struct Shared {
    /// Per thread: the phase and the unclaimed tasks lo..hi of the thread's share, in one
    /// word, so that a claim (compare-and-swap) succeeds only for a task of the phase it
    /// read. The owner claims from the front, others steal from the back.
    slots: Vec<Line<AtomicU64>>,
    job: UnsafeCell<Job>,
    /// Tasks of the current phase finished.
    finished: Line<AtomicUsize>,
    panicked: AtomicBool,
    /// When the current phase was published, ns since `epoch` (written by the owner).
    published_ns: Line<AtomicU64>,
    epoch: Instant,
    /// Hand-off latencies seen by the helpers since the last [`Team::take_handoffs`].
    handoffs: Line<[AtomicU64; HANDOFF_BUCKETS]>,
    quit: AtomicBool,
    sleepers: AtomicUsize,
    lock: Mutex<()>,
    wake: Condvar,
}

// SAFETY: `job` is written only by the team's owner while no task of a phase is claimed
// (before the phase's slots are published, or after all its tasks finished); helpers read
// it only after claiming a task of the phase, which keeps the phase (and the job) alive.
unsafe impl Sync for Shared {}
unsafe impl Send for Shared {}

impl Shared {
    /// Claim a task of phase `phase` from slot `t`: its first (`front`, the owner) or its
    /// last (a thief); `None` once the slot has none of this phase.
    fn claim(&self, t: usize, phase: u64, front: bool) -> Option<usize> {
        let slot = &self.slots[t];
        let mut w = slot.load(Ordering::Acquire);
        loop {
            let (p, lo, hi) = unpack(w);
            if p != phase || lo >= hi {
                return None;
            }
            let (next, task) = if front {
                (pack(p, lo + 1, hi), lo)
            } else {
                (pack(p, lo, hi - 1), hi - 1)
            };
            match slot.compare_exchange_weak(w, next, Ordering::AcqRel, Ordering::Acquire) {
                Ok(_) => return Some(task),
                Err(now) => w = now,
            }
        }
    }

    fn run_task(&self, i: usize) {
        // SAFETY: a claimed task keeps its phase alive (see `Shared`).
        let f = unsafe { &**self.job.get() };
        if catch_unwind(AssertUnwindSafe(|| f(i))).is_err() {
            self.panicked.store(true, Ordering::Relaxed);
        }
        self.finished.fetch_add(1, Ordering::Release);
    }

    /// Thread `me`'s part of phase `phase`: its own share from the front, then the others'
    /// from the back.
    fn work(&self, me: usize, phase: u64) {
        while let Some(i) = self.claim(me, phase, true) {
            self.run_task(i);
        }
        let t = self.slots.len();
        for k in 1..t {
            let other = (me + k) % t;
            while let Some(i) = self.claim(other, phase, false) {
                self.run_task(i);
            }
        }
    }
}

/// Dedicated threads for the phases of one run: `threads - 1` helpers plus the caller.
///
/// Each phase splits its tasks into equal contiguous shares, thread t's share being the
/// t-th: the same ball parts and pair chunks go to the same thread in every phase and
/// step, so their data stay in that core's cache (with tasks handed out in any order the
/// first phase of a step spent ~4x longer fetching what the other core had just written:
/// 25 % of a step instead of 6 %, docs/performance.md). A thread that finishes its share
/// takes the others' last tasks, so uneven work (the bottom of a bed) still evens out.
/// Phases do not nest: a `Team` is not `Sync` (its phase counter is a `Cell`), so a task,
/// which must be `Sync`, cannot reach the team to start a phase of its own.
pub struct Team {
    shared: Arc<Shared>,
    helpers: Vec<JoinHandle<()>>,
    phase: std::cell::Cell<u64>,
}

impl Team {
    /// A team of `threads` threads (the caller counts as one; 1 = no helper).
    pub fn new(threads: usize) -> Team {
        let threads = threads.max(1);
        let noop: &'static (dyn Fn(usize) + Sync) = &|_| {};
        let shared = Arc::new(Shared {
            slots: (0..threads).map(|_| Line(AtomicU64::new(0))).collect(),
            job: UnsafeCell::new(noop as Job),
            finished: Line(AtomicUsize::new(0)),
            panicked: AtomicBool::new(false),
            published_ns: Line(AtomicU64::new(0)),
            epoch: Instant::now(),
            handoffs: Line([const { AtomicU64::new(0) }; HANDOFF_BUCKETS]),
            quit: AtomicBool::new(false),
            sleepers: AtomicUsize::new(0),
            lock: Mutex::new(()),
            wake: Condvar::new(),
        });
        let helpers = (1..threads)
            .map(|k| {
                let s = Arc::clone(&shared);
                std::thread::Builder::new()
                    .name(format!("bic-team-{k}"))
                    .spawn(move || helper(&s, k))
                    .expect("spawning a team thread")
            })
            .collect();
        Team {
            shared,
            helpers,
            phase: std::cell::Cell::new(0),
        }
    }

    /// Threads of the team, the caller included.
    pub fn threads(&self) -> usize {
        self.helpers.len() + 1
    }

    /// Add the hand-off latencies counted since the last call to `into`, and restart.
    pub fn take_handoffs(&self, into: &mut Handoffs) {
        for (a, c) in into.counts.iter_mut().zip(self.shared.handoffs.0.iter()) {
            if c.load(Ordering::Relaxed) > 0 {
                *a += c.swap(0, Ordering::Relaxed);
            }
        }
    }

    fn run(&self, n: usize, f: &(dyn Fn(usize) + Sync)) {
        if self.helpers.is_empty() || n <= 1 {
            (0..n).for_each(f);
            return;
        }
        if n > MAX_TASKS {
            // More tasks than a slot holds: run them in groups.
            let groups = n.div_ceil(MAX_TASKS);
            return self.run(groups, &|g| {
                (g * MAX_TASKS..((g + 1) * MAX_TASKS).min(n)).for_each(f)
            });
        }
        let s = &*self.shared;
        // Phase 0 is never used: a fresh slot (word 0) holds no phase.
        let phase = (self.phase.get() % PHASE_MASK) + 1;
        self.phase.set(phase);
        // SAFETY: no task is claimed now (the last phase finished all of its tasks), so
        // no helper reads `job`; the lifetime is erased only until this call returns,
        // after every task of the phase has finished.
        unsafe {
            *s.job.get() = std::mem::transmute::<&(dyn Fn(usize) + Sync), Job>(f);
        }
        s.finished.store(0, Ordering::Relaxed);
        // Published before the slots (their SeqCst stores order it for the helpers).
        s.published_ns
            .store(s.epoch.elapsed().as_nanos() as u64, Ordering::Relaxed);
        let t = self.threads();
        for (k, slot) in s.slots.iter().enumerate() {
            slot.store(pack(phase, k * n / t, (k + 1) * n / t), Ordering::SeqCst);
        }
        if s.sleepers.load(Ordering::SeqCst) > 0 {
            let _g = s.lock.lock().unwrap_or_else(|e| e.into_inner());
            s.wake.notify_all();
        }
        s.work(0, phase);
        // Every task is claimed; wait for those still running on helpers.
        let mut spins = 0u32;
        while s.finished.load(Ordering::Acquire) < n {
            spins += 1;
            if spins < 1 << 14 {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
        if s.panicked.swap(false, Ordering::Relaxed) {
            panic!("a task of a parallel phase panicked");
        }
    }
}

/// Helper `me`: wait for a new phase in its slot (spin, then yield, then park), work on
/// it, repeat.
fn helper(s: &Shared, me: usize) {
    let mut seen = 0u64;
    let fresh = |seen: u64, order: Ordering| {
        let (p, _, _) = unpack(s.slots[me].load(order));
        (p != seen).then_some(p)
    };
    loop {
        let t0 = Instant::now();
        let mut spins = 0u32;
        let phase = loop {
            if s.quit.load(Ordering::Acquire) {
                return;
            }
            if let Some(p) = fresh(seen, Ordering::Acquire) {
                break p;
            }
            spins = spins.wrapping_add(1);
            if !spins.is_multiple_of(64) {
                std::hint::spin_loop();
                continue;
            }
            let idle = t0.elapsed();
            if idle < SPIN_FOR {
                continue;
            } else if idle < PARK_AFTER {
                std::thread::yield_now();
            } else {
                let g = s.lock.lock().unwrap_or_else(|e| e.into_inner());
                s.sleepers.fetch_add(1, Ordering::SeqCst);
                if fresh(seen, Ordering::SeqCst).is_none() && !s.quit.load(Ordering::SeqCst) {
                    // The timeout only bounds a wake-up lost to a race; phases never
                    // wait for a helper that has not claimed one of their tasks.
                    let _ = s.wake.wait_timeout(g, Duration::from_millis(50));
                }
                s.sleepers.fetch_sub(1, Ordering::SeqCst);
            }
        };
        seen = phase;
        let now = s.epoch.elapsed().as_nanos() as u64;
        let lag = now.saturating_sub(s.published_ns.load(Ordering::Relaxed));
        s.handoffs.0[handoff_bucket(lag)].fetch_add(1, Ordering::Relaxed);
        s.work(me, phase);
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        self.shared.quit.store(true, Ordering::SeqCst);
        {
            let _g = self.shared.lock.lock().unwrap_or_else(|e| e.into_inner());
            self.shared.wake.notify_all();
        }
        for h in self.helpers.drain(..) {
            let _ = h.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn squares(exec: Exec, n: usize) -> Vec<u64> {
        let mut out = vec![0u64; n];
        let parts = Parts::new(&mut out, 3);
        let count = parts.count();
        exec.for_each(count, |c| {
            // SAFETY: one call per task index.
            let part = unsafe { parts.get(c) };
            for (k, x) in part.iter_mut().enumerate() {
                let i = (c * 3 + k) as u64;
                *x += i * i;
            }
        });
        out
    }

    #[test]
    fn every_task_runs_once_on_every_executor() {
        let want: Vec<u64> = (0..1000u64).map(|i| i * i).collect();
        assert_eq!(squares(Exec::Serial, 1000), want);
        assert_eq!(squares(Exec::Rayon, 1000), want);
        for threads in [1, 2, 3] {
            let team = Team::new(threads);
            // Many short phases back to back, and phases after the helpers parked.
            for round in 0..500 {
                assert_eq!(squares(Exec::Team(&team), 1000), want, "round {round}");
            }
            std::thread::sleep(PARK_AFTER * 3);
            assert_eq!(squares(Exec::Team(&team), 1000), want);
            assert_eq!(squares(Exec::Team(&team), 0), Vec::<u64>::new());
        }
    }

    #[test]
    fn tasks_run_on_helpers_and_max_is_exact() {
        let team = Team::new(2);
        let m = MaxF64::new();
        let main = std::thread::current().id();
        let others = AtomicUsize::new(0);
        for _ in 0..200 {
            Exec::Team(&team).for_each(64, |i| {
                m.add(i as f64 * 0.5);
                m.add(f64::NAN);
                if std::thread::current().id() != main {
                    others.fetch_add(1, Ordering::Relaxed);
                }
                // Long enough that the helper takes some of the tasks.
                std::thread::sleep(Duration::from_micros(20));
            });
        }
        assert_eq!(m.get(), 31.5);
        assert!(
            others.load(Ordering::Relaxed) > 0,
            "the helper never ran a task"
        );
        // The helper saw phases, and each hand-off it saw is counted once.
        let mut h = Handoffs::default();
        team.take_handoffs(&mut h);
        assert!(h.total() > 0 && h.total() <= 200, "{h:?}");
        assert!(h.median_ns().is_some());
        let mut again = Handoffs::default();
        team.take_handoffs(&mut again);
        assert_eq!(again.total(), 0, "taken twice");
    }

    /// Bucket k holds [2^(k-1), 2^k) ns; the median is its bucket's geometric middle.
    #[test]
    fn handoff_buckets_and_median() {
        assert_eq!(handoff_bucket(0), 0);
        assert_eq!(handoff_bucket(1), 1);
        assert_eq!(handoff_bucket(255), 8);
        assert_eq!(handoff_bucket(256), 9);
        assert_eq!(handoff_bucket(u64::MAX), HANDOFF_BUCKETS - 1);
        let mut h = Handoffs::default();
        assert_eq!(h.median_ns(), None);
        // 3 hand-offs of ~200 ns (bucket 8: 128..256), 2 of ~1,400 ns (bucket 11).
        h.counts[8] = 3;
        h.counts[11] = 2;
        let m = h.median_ns().unwrap();
        assert!((m - 128.0 * std::f64::consts::SQRT_2).abs() < 1e-9, "{m}");
        h.counts[11] = 4;
        let m = h.median_ns().unwrap();
        assert!((m - 1024.0 * std::f64::consts::SQRT_2).abs() < 1e-9, "{m}");
        let mut sum = Handoffs::default();
        sum.add(&h);
        sum.add(&h);
        assert_eq!(sum.total(), 14);
    }

    #[test]
    fn a_panicking_task_is_reported_and_the_team_goes_on() {
        let team = Team::new(2);
        let r = catch_unwind(AssertUnwindSafe(|| {
            Exec::Team(&team).for_each(16, |i| assert!(i != 7, "task 7"))
        }));
        assert!(r.is_err());
        assert_eq!(
            squares(Exec::Team(&team), 10),
            (0..10u64).map(|i| i * i).collect::<Vec<_>>()
        );
    }
}
