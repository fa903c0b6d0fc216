//! A small pool of persistent worker threads on which the calling thread works too.
//!
//! [`Workers::run`] hands one job (a closure borrowing the caller's stack) to every worker,
//! runs it on the calling thread as well, and returns once the caller's run has ended and
//! every worker that took the job has finished it. A worker that wakes up after the caller
//! retracted the job does not touch it: the caller waits only for work in flight, never for a
//! late wake-up. [`Workers::run_chunks`] builds on it: the caller and the workers take
//! fixed-size chunks of rows from a shared queue until none are left.
//!
//! Nothing is allocated per call (no boxed job, no queue node): the job is published by
//! reference under a mutex, and the threads are woken with a condition variable.

use std::any::Any;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};
use std::thread::JoinHandle;
use uwarm_core::{Error, Result};

/// A job as the workers see it: its lifetime erased (see the SAFETY note in [`Workers::run`]).
type JobRef = &'static (dyn Fn() + Sync);

/// What the caller and the workers share, under [`Shared::state`].
struct State {
    /// The published job; None outside a [`Workers::run`] or once the caller retracted it.
    job: Option<JobRef>,
    /// Incremented by every [`Workers::run`]: a worker takes each job at most once.
    epoch: u64,
    /// Workers running the job now.
    active: usize,
    /// The first panic of a worker in this run, re-raised on the caller.
    panic: Option<Box<dyn Any + Send>>,
    /// Set on drop: the workers exit.
    shutdown: bool,
    /// Workers that have started their loop (their start-up allocations are done).
    started: usize,
    /// Workers asleep on [`Shared::wake`] (the caller notifies only if some are).
    sleeping: usize,
    /// The caller is asleep on [`Shared::idle`] (the last worker out notifies only then).
    caller_waiting: bool,
}

/// How long a thread spins on [`Shared::epoch_hint`] / [`Shared::active_hint`] before it
/// sleeps on a condition variable: long enough to cover the Python side between two batch
/// steps, so that a step wakes no one by a system call (as rayon's workers spin, then park).
const SPIN: Duration = Duration::from_micros(100);

/// Spin until `done()` or [`SPIN`] has passed; whether `done()` held.
fn spin_until(done: impl Fn() -> bool) -> bool {
    let t0 = Instant::now();
    loop {
        for _ in 0..64 {
            if done() {
                return true;
            }
            std::hint::spin_loop();
        }
        if t0.elapsed() >= SPIN {
            return done();
        }
    }
}

struct Shared {
    state: Mutex<State>,
    /// Wakes the workers: a new job or shutdown.
    wake: Condvar,
    /// Wakes the caller: `active` fell to 0.
    idle: Condvar,
    /// Copy of `State::epoch`, read without the lock by spinning workers.
    epoch_hint: AtomicU64,
    /// Copy of `State::active`, read without the lock by the spinning caller.
    active_hint: AtomicUsize,
}

/// Lock, ignoring poisoning: no code panics while holding [`Shared::state`] (jobs run
/// outside it), and the chunk queues hold no invariant a panic could break.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Rows of work that can be split from the front (the envs, their flags, the input and output
/// rows of one call), for [`Workers::run_chunks`].
pub(crate) trait SplitFront: Send {
    /// Remove the first `k` rows and return them.
    fn split_front(&mut self, k: usize) -> Self;
}

/// `width` elements per row of a mutable row-major buffer.
pub(crate) struct RowsMut<'a, T>(pub &'a mut [T], pub usize);
/// `width` elements per row of a shared row-major buffer.
pub(crate) struct Rows<'a, T>(pub &'a [T], pub usize);

impl<T: Send> SplitFront for RowsMut<'_, T> {
    fn split_front(&mut self, k: usize) -> Self {
        let (a, b) = std::mem::take(&mut self.0).split_at_mut(k * self.1);
        self.0 = b;
        RowsMut(a, self.1)
    }
}
impl<T: Sync> SplitFront for Rows<'_, T> {
    fn split_front(&mut self, k: usize) -> Self {
        let (a, b) = self.0.split_at(k * self.1);
        self.0 = b;
        Rows(a, self.1)
    }
}
macro_rules! split_tuple {
    ($($t:ident $i:tt),+) => {
        impl<$($t: SplitFront),+> SplitFront for ($($t,)+) {
            fn split_front(&mut self, k: usize) -> Self {
                ($(self.$i.split_front(k),)+)
            }
        }
    };
}
split_tuple!(A 0, B 1);
split_tuple!(A 0, B 1, C 2);
split_tuple!(A 0, B 1, C 2, D 3);
split_tuple!(A 0, B 1, C 2, D 3, E 4);

/// `threads − 1` worker threads; the caller of [`Workers::run`] is the last thread.
pub(crate) struct Workers {
    shared: Arc<Shared>,
    handles: Vec<JoinHandle<()>>,
    threads: usize,
}

impl std::fmt::Debug for Workers {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Workers").field("threads", &self.threads).finish()
    }
}

impl Workers {
    /// `threads` threads in all (≥ 1): `threads − 1` workers named `uwarm-env-{i}`, plus the
    /// caller of [`Workers::run`].
    pub(crate) fn new(threads: usize) -> Result<Workers> {
        let shared = Arc::new(Shared {
            state: Mutex::new(State {
                job: None,
                epoch: 0,
                active: 0,
                panic: None,
                shutdown: false,
                started: 0,
                sleeping: 0,
                caller_waiting: false,
            }),
            wake: Condvar::new(),
            idle: Condvar::new(),
            epoch_hint: AtomicU64::new(0),
            active_hint: AtomicUsize::new(0),
        });
        let mut w = Workers { shared, handles: Vec::with_capacity(threads.saturating_sub(1)), threads };
        for i in 0..threads.saturating_sub(1) {
            let s = w.shared.clone();
            let h = std::thread::Builder::new().name(format!("uwarm-env-{i}")).spawn(move || worker(&s)).map_err(|e| Error::InvalidParameter {
                name: "num_threads".into(),
                value: threads.to_string(),
                expected: format!("a thread count this system can start ({e})"),
            })?;
            w.handles.push(h); // on error, drop(w) stops the workers started so far
        }
        // Wait until every worker runs its loop, so that no thread start-up (which allocates)
        // overlaps the first calls.
        let mut s = lock(&w.shared.state);
        while s.started < w.handles.len() {
            s = w.shared.idle.wait(s).unwrap_or_else(PoisonError::into_inner);
        }
        drop(s);
        Ok(w)
    }

    /// Threads in all, the caller included.
    pub(crate) fn threads(&self) -> usize {
        self.threads
    }

    /// Run `f` on the calling thread and on every worker that wakes up while the caller is
    /// still running it; return when the caller's `f` has returned and no worker is in `f`.
    /// A panic in any `f` is re-raised here (the worker's first, else the caller's), after
    /// every thread has left `f`.
    pub(crate) fn run<F: Fn() + Sync>(&mut self, f: &F) {
        if self.handles.is_empty() {
            return f();
        }
        let job: &(dyn Fn() + Sync + '_) = f;
        // SAFETY: only the lifetime is erased. The workers use `job` only between taking it
        // (`active += 1`, under the lock, while `state.job` is Some) and `active -= 1`; this
        // function retracts it (`state.job = None`) and then waits, under the same lock,
        // until `active == 0` before it returns or unwinds (the caller's own run of `f` is
        // inside `catch_unwind`, and nothing else here can panic), so no worker uses `job`
        // after `f`'s borrow ends.
        let job: JobRef = unsafe { std::mem::transmute::<&(dyn Fn() + Sync + '_), JobRef>(job) };
        let sleepers = {
            let mut s = lock(&self.shared.state);
            s.job = Some(job);
            s.epoch = s.epoch.wrapping_add(1);
            self.shared.epoch_hint.store(s.epoch, Ordering::Release);
            s.sleeping
        };
        if sleepers > 0 {
            self.shared.wake.notify_all();
        }
        let mine = catch_unwind(AssertUnwindSafe(f));
        let theirs = {
            let mut s = lock(&self.shared.state);
            s.job = None;
            while s.active > 0 {
                // spin first (the workers' chunks in flight end within microseconds), then sleep
                drop(s);
                spin_until(|| self.shared.active_hint.load(Ordering::Acquire) == 0);
                s = lock(&self.shared.state);
                if s.active > 0 {
                    s.caller_waiting = true;
                    s = self.shared.idle.wait(s).unwrap_or_else(PoisonError::into_inner);
                    s.caller_waiting = false;
                }
            }
            s.panic.take()
        };
        if let Some(p) = theirs {
            resume_unwind(p);
        }
        if let Err(p) = mine {
            resume_unwind(p);
        }
    }

    /// Apply `f` to `n` rows of `work` in chunks taken from a shared queue by the caller and
    /// the workers until none are left. Guided scheduling: a chunk is a multiple of `chunk` rows
    /// (the last may be shorter), about the rows left / (2 × threads), so large first and
    /// `chunk` at the end: few takes of the queue's lock, and the threads still end together.
    /// Every chunk runs, even after one failed; the error returned is that of the failing chunk
    /// nearest the front (within a chunk, `f` decides: the batch stops at its first error).
    pub(crate) fn run_chunks<W, F>(&mut self, n: usize, chunk: usize, work: W, f: F) -> Result<()>
    where
        W: SplitFront,
        F: Fn(W) -> Result<()> + Sync,
    {
        struct Queue<W> {
            rest: W,
            left: usize,
            next: usize,
        }
        let chunk = chunk.max(1);
        let threads = self.threads;
        let queue = Mutex::new(Queue { rest: work, left: n, next: 0 });
        let first_error: Mutex<Option<(usize, Error)>> = Mutex::new(None);
        let job = || loop {
            let (i, part) = {
                let mut q = lock(&queue);
                if q.left == 0 {
                    break;
                }
                let k = q.left.min(guided(q.left, chunk, threads));
                q.left -= k;
                q.next += 1;
                (q.next - 1, q.rest.split_front(k))
            };
            if let Err(e) = f(part) {
                let mut first = lock(&first_error);
                if first.as_ref().is_none_or(|(j, _)| i < *j) {
                    *first = Some((i, e));
                }
            }
        };
        self.run(&job);
        match first_error.into_inner().unwrap_or_else(PoisonError::into_inner) {
            Some((_, e)) => Err(e),
            None => Ok(()),
        }
    }
}

/// The next chunk's size with `left` rows left: about left / (2 × threads), rounded up to a
/// multiple of `chunk`, at least `chunk`.
fn guided(left: usize, chunk: usize, threads: usize) -> usize {
    let share = left / (2 * threads.max(1));
    share.div_ceil(chunk).max(1) * chunk
}

impl Drop for Workers {
    fn drop(&mut self) {
        lock(&self.shared.state).shutdown = true;
        self.shared.wake.notify_all();
        for h in self.handles.drain(..) {
            let _ = h.join(); // a worker catches its jobs' panics, so join does not fail
        }
    }
}

/// A worker's loop: wait for a job of a new epoch, run it once, report, until shutdown.
fn worker(shared: &Shared) {
    let mut seen = 0u64;
    lock(&shared.state).started += 1;
    shared.idle.notify_all();
    loop {
        // spin for the next job before sleeping (no system call to wake this thread then)
        spin_until(|| shared.epoch_hint.load(Ordering::Acquire) != seen);
        let job = {
            let mut s = lock(&shared.state);
            loop {
                if s.shutdown {
                    return;
                }
                if s.epoch != seen {
                    seen = s.epoch;
                    if let Some(j) = s.job {
                        s.active += 1;
                        shared.active_hint.store(s.active, Ordering::Release);
                        break j;
                    }
                }
                s.sleeping += 1;
                s = shared.wake.wait(s).unwrap_or_else(PoisonError::into_inner);
                s.sleeping -= 1;
            }
        };
        let r = catch_unwind(AssertUnwindSafe(job));
        let mut s = lock(&shared.state);
        if let Err(p) = r {
            s.panic.get_or_insert(p);
        }
        s.active -= 1;
        shared.active_hint.store(s.active, Ordering::Release);
        if s.active == 0 && s.caller_waiting {
            shared.idle.notify_all();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn guided_chunks_shrink_to_the_minimum() {
        // 256 rows, 2 threads, multiples of 8: 64, 48, 40, 32, … down to 8.
        let (mut left, mut sizes) = (256, vec![]);
        while left > 0 {
            let k = left.min(guided(left, 8, 2));
            sizes.push(k);
            left -= k;
        }
        assert_eq!(sizes[..3], [64, 48, 40]);
        assert!(sizes.windows(2).all(|w| w[0] >= w[1]) && *sizes.last().unwrap() <= 8);
        assert_eq!(sizes.iter().sum::<usize>(), 256);
        assert_eq!(guided(3, 8, 4), 8);
    }

    #[test]
    fn every_row_once_first_error_by_position_any_thread_count() {
        for threads in 1..=4 {
            let mut w = Workers::new(threads).unwrap();
            assert_eq!(w.threads(), threads);
            for (n, chunk) in [(0, 4), (1, 4), (3, 4), (17, 4), (64, 8), (5, 1)] {
                let mut seen = vec![0u32; n];
                let ids: Vec<usize> = (0..n).collect();
                w.run_chunks(n, chunk, (RowsMut(&mut seen[..], 1), Rows(&ids[..], 1)), |(s, i)| {
                    // A multiple of `chunk` rows, but the last chunk; never more than a share.
                    let last = i.0.last() == Some(&(n - 1));
                    assert!(!s.0.is_empty() && s.0.len() == i.0.len() && (s.0.len() % chunk == 0 || last));
                    assert!(s.0.len() <= guided(n, chunk, threads));
                    for (s, i) in s.0.iter_mut().zip(i.0) {
                        *s += 1 + *i as u32;
                    }
                    Ok(())
                })
                .unwrap();
                assert!(seen.iter().enumerate().all(|(i, s)| *s == 1 + i as u32), "{threads} threads, {n} rows: {seen:?}");
            }
            // Rows 5 and 13 fail (chunks 1 and 3 of 4 rows): every chunk still runs, and the
            // error is that of row 5, whichever thread met which first.
            for _ in 0..20 {
                let done = AtomicUsize::new(0);
                let ids: Vec<usize> = (0..16).collect();
                let r = w.run_chunks(16, 4, Rows(&ids[..], 1), |i| {
                    done.fetch_add(i.0.len(), Ordering::Relaxed);
                    match i.0.iter().find(|i| **i == 5 || **i == 13) {
                        Some(i) => Err(Error::State(format!("row {i}"))),
                        None => Ok(()),
                    }
                });
                assert!(matches!(r, Err(Error::State(m)) if m == "row 5"));
                assert_eq!(done.load(Ordering::Relaxed), 16);
            }
        }
    }

    #[test]
    fn a_panic_reaches_the_caller_and_the_pool_still_works() {
        let mut w = Workers::new(3).unwrap();
        for _ in 0..10 {
            let ids: Vec<usize> = (0..12).collect();
            let r = catch_unwind(AssertUnwindSafe(|| {
                w.run_chunks(12, 1, Rows(&ids[..], 1), |i| {
                    assert!(i.0[0] != 7, "row 7");
                    Ok(())
                })
            }));
            assert!(r.is_err());
            let count = AtomicUsize::new(0);
            w.run(&|| {
                count.fetch_add(1, Ordering::Relaxed);
            });
            assert!((1..=3).contains(&count.load(Ordering::Relaxed)));
        }
    }
}
