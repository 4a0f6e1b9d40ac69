//! The scenario engine of a sweep: worker threads take grid indices from a shared
//! counter, run each scenario, and hand the outcomes to the caller in index order
//! through a bounded reorder buffer; fault preparations are shared through a bounded
//! cache. Memory does not grow with the number of scenarios.

use super::{Cell, Outcome};
use crate::case::Case;
use crate::error::{Error, Result};
use crate::scenario::{
    PreFault, PreFaultKey, Prepared, SimSpec, prepare_on, prepare_pre_fault, simulate_prepared,
};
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

/// The preparation key of a spec: everything [`prepare`] depends on: its pre-fault part
/// ([`PreFault::key_of`]: operating point, law, plant, network form, whether the spec
/// gives the gains; the law decides which components run and the network form) and the
/// fault location and sequence, bus fault or events; not the clearing time.
pub fn prep_key(s: &SimSpec) -> String {
    format!(
        "{:?}|{}",
        PreFault::key_of(s),
        s.disturbance.preparation_key()
    )
}

type Shared = std::result::Result<Arc<Prepared>, Arc<Error>>;
type SharedPreFault = std::result::Result<Arc<PreFault>, Arc<Error>>;

/// Preparations by [`prep_key`], at most `cap` of them; one preparation per key even
/// when several workers ask at once (the others wait for it). The pre-fault part of
/// each (transient case, pre-fault equilibrium) is computed once per operating point,
/// law, plant and network form and shared by every fault prepared on it (the runs are
/// the same to the bit: `tests/pre_fault.rs`).
struct PrepCache {
    cap: usize,
    inner: Mutex<CacheInner>,
    pre: Mutex<HashMap<PreFaultKey, Arc<OnceLock<SharedPreFault>>>>,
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
            pre: Mutex::new(HashMap::new()),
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
        cell.get_or_init(|| {
            let pre = self.pre_fault(case, spec)?;
            prepare_on(&pre, spec).map(Arc::new).map_err(Arc::new)
        })
        .clone()
    }

    /// The pre-fault part of `spec`'s preparation, computed once per key.
    fn pre_fault(
        &self,
        case: &Case,
        spec: &SimSpec,
    ) -> std::result::Result<Arc<PreFault>, Arc<Error>> {
        let cell = lock(&self.pre)
            .entry(PreFault::key_of(spec))
            .or_insert_with(|| Arc::new(OnceLock::new()))
            .clone();
        cell.get_or_init(|| {
            prepare_pre_fault(case, spec)
                .map(Arc::new)
                .map_err(Arc::new)
        })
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
        lambda: spec.disturbance.lambda().unwrap_or(f64::NAN),
        t1: spec.disturbance.times().map_or(f64::NAN, |t| t.t1_s),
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case::DEFAULT_CASE;
    use crate::models::Law;
    use crate::study::{self, RunOptions};

    fn case() -> Case {
        Case::from_toml_str(DEFAULT_CASE).unwrap()
    }

    /// Scenario `i` of a 3 lambda x 4 t1 grid of short runs; lambda index 1 on an
    /// operating point that does not exist, so its scenarios fail.
    fn spec(case: &Case, i: usize) -> Result<SimSpec> {
        let lambda = [0.1, 0.5, 0.9][i / 4];
        let t1 = [0.15, 0.2, 0.3, 0.45][i % 4];
        let o = RunOptions {
            t_end: Some(0.6),
            ..RunOptions::default()
        };
        let mut s = study::spec_from(case, "II", &o, Some(lambda), t1, &|_| "field")?;
        if i / 4 == 1 {
            s.op = "nowhere".into();
        }
        s.stop_when_unstable = true;
        s.record_rows = false;
        Ok(s)
    }

    fn run(case: &Case, limits: StreamLimits, threads: usize) -> Vec<(usize, String)> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut got = Vec::new();
        run_stream(
            case,
            0..12,
            |i| spec(case, i),
            &pool,
            &ProgressBar::hidden(),
            limits,
            |i, o| {
                got.push((
                    i,
                    match o {
                        Ok(c) => format!("{} {} {}", c.law.name(), c.stable, c.max_separation_deg),
                        Err(e) => format!("error: {e}"),
                    },
                ));
                Ok(())
            },
        )
        .unwrap();
        got
    }

    #[test]
    fn outcomes_come_in_order_whatever_the_window_and_cache() {
        let case = case();
        let reference = run(&case, StreamLimits::default(), 1);
        assert_eq!(
            reference.iter().map(|r| r.0).collect::<Vec<_>>(),
            (0..12).collect::<Vec<_>>()
        );
        for (i, r) in &reference {
            assert_eq!(r.starts_with("error: "), (4..8).contains(i), "{i}: {r}");
        }
        assert!(reference[4].1.contains("nowhere"), "{}", reference[4].1);
        assert!(reference[0].1.starts_with(Law::None.name()));
        // A window of one scenario, a cache of one preparation (evicted at every lambda).
        for (window, prepared) in [(1, 1), (2, 1), (3, 2)] {
            assert_eq!(
                run(&case, StreamLimits { window, prepared }, 2),
                reference,
                "window {window}, cache {prepared}"
            );
        }
    }

    #[test]
    fn a_sink_error_stops_the_sweep_and_is_returned() {
        let case = case();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let mut seen = 0;
        let r = run_stream(
            &case,
            0..12,
            |i| spec(&case, i),
            &pool,
            &ProgressBar::hidden(),
            StreamLimits::default(),
            |i, _| {
                seen += 1;
                if i == 2 {
                    Err(Error::bad_input("disk full"))
                } else {
                    Ok(())
                }
            },
        );
        assert_eq!(r.unwrap_err().to_string(), "disk full");
        assert_eq!(seen, 3);
    }

    #[test]
    fn a_panicking_scenario_reaches_the_caller_instead_of_hanging() {
        let case = case();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            run_stream(
                &case,
                0..12,
                |i| {
                    assert!(i != 5, "scenario 5 panics");
                    spec(&case, i)
                },
                &pool,
                &ProgressBar::hidden(),
                StreamLimits::default(),
                |_, _| Ok(()),
            )
        }));
        assert!(r.is_err());
    }
}
