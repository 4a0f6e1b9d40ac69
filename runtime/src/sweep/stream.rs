//! The scenario engine of a sweep: worker threads take grid indices from a shared
//! counter, run each scenario, and hand the outcomes to the caller in index order
//! through a bounded reorder buffer; fault preparations are shared through a bounded
//! cache. Memory does not grow with the number of scenarios.

use super::{Cell, Outcome};
use crate::case::Case;
use crate::error::{Error, Result};
use crate::scenario::{Prepared, SimSpec, prepare, simulate_prepared};
use indicatif::ProgressBar;
use std::collections::{BTreeMap, HashMap};
use std::ops::Range;
use std::sync::{Arc, Condvar, Mutex, MutexGuard, OnceLock};

/// Bounds of a streamed sweep.
#[derive(Clone, Copy, Debug)]
pub struct StreamLimits {
    /// Scenarios in flight or waiting for an earlier one (the reorder window).
    pub window: usize,
    /// Fault preparations kept (least recently used evicted first).
    pub prepared: usize,
}

impl Default for StreamLimits {
    fn default() -> Self {
        StreamLimits {
            window: 4096,
            prepared: 256,
        }
    }
}

/// The preparation key of a spec: everything [`prepare`] depends on (operating point,
/// plant, fault location and sequence, bus fault, events), not the law or clearing time.
pub fn prep_key(s: &SimSpec) -> String {
    format!(
        "{}|{:?}|{}|{}|{:?}|{:?}|{:?}|{:?}|{:?}",
        s.op,
        s.plant,
        s.fault.line,
        s.fault.circuit,
        s.fault.lambda.to_bits(),
        s.fault.t0_s.to_bits(),
        s.fault.t2_s.is_some(),
        s.bus_fault,
        s.events
    )
}

type Shared = std::result::Result<Arc<Prepared>, Arc<Error>>;

/// Preparations by [`prep_key`], at most `cap` of them; one preparation per key even
/// when several workers ask at once (the others wait for it).
struct PrepCache {
    cap: usize,
    inner: Mutex<CacheInner>,
}

#[derive(Default)]
struct CacheInner {
    clock: u64,
    map: HashMap<String, (u64, Arc<OnceLock<Shared>>)>,
}

impl PrepCache {
    fn new(cap: usize) -> Self {
        PrepCache {
            cap: cap.max(1),
            inner: Mutex::new(CacheInner::default()),
        }
    }

    fn get(&self, case: &Case, spec: &SimSpec) -> Shared {
        let key = prep_key(spec);
        let cell = {
            let mut g = lock(&self.inner);
            g.clock += 1;
            let now = g.clock;
            if let Some((stamp, cell)) = g.map.get_mut(&key) {
                *stamp = now;
                cell.clone()
            } else {
                if g.map.len() >= self.cap
                    && let Some(old) = g
                        .map
                        .iter()
                        .min_by_key(|(_, (stamp, _))| *stamp)
                        .map(|(k, _)| k.clone())
                {
                    g.map.remove(&old);
                }
                let cell = Arc::new(OnceLock::new());
                g.map.insert(key, (now, cell.clone()));
                cell
            }
        };
        cell.get_or_init(|| prepare(case, spec).map(Arc::new).map_err(Arc::new))
            .clone()
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// Run one scenario with a preparation from `cache`.
fn run_one(case: &Case, cache: &PrepCache, spec: Result<SimSpec>) -> Outcome {
    let spec = spec?;
    let prep = cache.get(case, &spec).map_err(Error::Shared)?;
    let r = simulate_prepared(&prep, &spec)?;
    Ok(Cell {
        op: spec.op.clone(),
        law: spec.law,
        lambda: spec.fault.lambda,
        t1: spec.fault.t1_s,
        stable: r.stable,
        max_separation_deg: r.max_separation_deg,
    })
}

/// Shared state of the workers and the writer.
struct State {
    /// Next index a worker takes.
    next_take: usize,
    /// Next index the writer hands to the sink.
    next_write: usize,
    /// Finished outcomes waiting for an earlier index.
    ready: BTreeMap<usize, Outcome>,
    /// Stop taking work (the sink failed or a worker panicked).
    stop: bool,
}

/// Run the scenarios `range` of a grid on `pool`, `spec_of(i)` building the spec of
/// scenario `i`, and give each outcome to `sink(i, outcome)` in index order, on the
/// calling thread, as soon as it and every earlier one have finished. At most
/// `limits.window` outcomes wait at any time and at most `limits.prepared` fault
/// preparations are kept. A failed scenario is its outcome (the sweep goes on); an error
/// returned by `sink` stops the sweep (work in flight is finished and dropped) and is
/// returned. `bar` ticks once per finished scenario.
pub fn run_stream<S, W>(
    case: &Case,
    range: Range<usize>,
    spec_of: S,
    pool: &rayon::ThreadPool,
    bar: &ProgressBar,
    limits: StreamLimits,
    mut sink: W,
) -> Result<()>
where
    S: Fn(usize) -> Result<SimSpec> + Sync,
    W: FnMut(usize, Outcome) -> Result<()>,
{
    let window = limits.window.max(1);
    let cache = PrepCache::new(limits.prepared);
    let state = Mutex::new(State {
        next_take: range.start,
        next_write: range.start,
        ready: BTreeMap::new(),
        stop: false,
    });
    // Workers wait on `room` for the window to move; the writer on `done`.
    let room = Condvar::new();
    let done = Condvar::new();
    let end = range.end;

    // A worker that panics stops the sweep (so the writer does not wait for it forever);
    // the panic itself reaches the caller when the scope joins.
    struct OnPanic<'a>(&'a Mutex<State>, &'a Condvar, &'a Condvar);
    impl Drop for OnPanic<'_> {
        fn drop(&mut self) {
            if std::thread::panicking() {
                lock(self.0).stop = true;
                self.1.notify_all();
                self.2.notify_all();
            }
        }
    }
    let worker = || {
        let _guard = OnPanic(&state, &room, &done);
        loop {
            let i = {
                let mut g = lock(&state);
                loop {
                    if g.stop || g.next_take >= end {
                        return;
                    }
                    if g.next_take < g.next_write + window {
                        break;
                    }
                    g = room.wait(g).unwrap_or_else(|e| e.into_inner());
                }
                g.next_take += 1;
                g.next_take - 1
            };
            let outcome = run_one(case, &cache, spec_of(i));
            bar.inc(1);
            let mut g = lock(&state);
            g.ready.insert(i, outcome);
            if i == g.next_write {
                done.notify_one();
            }
        }
    };

    std::thread::scope(|s| {
        s.spawn(|| {
            pool.broadcast(|_| worker());
        });
        let mut batch: Vec<(usize, Outcome)> = Vec::new();
        let mut result = Ok(());
        loop {
            {
                let mut g = lock(&state);
                loop {
                    if g.next_write >= end || g.stop {
                        break;
                    }
                    let next = g.next_write;
                    if let Some(o) = g.ready.remove(&next) {
                        batch.push((next, o));
                        g.next_write += 1;
                        continue;
                    }
                    if !batch.is_empty() {
                        break;
                    }
                    g = done.wait(g).unwrap_or_else(|e| e.into_inner());
                }
                room.notify_all();
            }
            if batch.is_empty() {
                break;
            }
            for (i, o) in batch.drain(..) {
                if let Err(e) = sink(i, o) {
                    result = Err(e);
                    break;
                }
            }
            if result.is_err() {
                lock(&state).stop = true;
                room.notify_all();
                break;
            }
        }
        result
    })
}
