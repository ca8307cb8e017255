//! The one runner of a list of independent jobs: the cases of a sweep and of the paper's study,
//! the readings, the held-out trips, the learning bands, the frequencies of a measured
//! response, the delay cases and robustness cases of `pcsim beyond`.
//!
//! A [`Grid`] is an executor in the manner of argmin's: what runs is a slice of jobs and a pure
//! function `f(index, &job)`; how it runs is the grid's settings (a rayon pool of N threads or
//! the current pool, the shard, the jobs already done, a limit) and an [`JobObserver`] that sees
//! each job start and finish and can ask to stop. The results come back in job order whatever
//! the thread count and the scheduling ([`Grid::run`]: one `Option` per job, `None` for a job
//! not run), so a grid of pure jobs is deterministic to the bit.
//!
//! Which jobs run ([`Grid::selected`]): those of the shard ([`Shard`]: job i belongs to shard
//! K/N when i mod N = K − 1, plus the jobs [`Grid::in_every_shard`] names), less the jobs
//! [`Grid::resume`] says are done, the first [`Grid::limit`] of them; a stop request of the
//! observer leaves the jobs not yet started unrun (the running ones finish).
//!
//! The pool: [`Grid::current`] runs on the pool of the caller (the global pool, or the one a
//! caller up the stack installed), [`Grid::threads`] on a pool of its own, which
//! [`Grid::install`] also lends to work that is not a list of jobs (an identification before
//! a study's runs). A job may itself run in parallel (the eigen-solver, a nested grid): it
//! shares the same pool.

use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Watches the jobs of a [`Grid`]. Methods are called from the worker threads.
pub trait JobObserver<R>: Sync {
    /// Job `job` (its index in the job list) is about to start.
    fn started(&self, _job: usize) {}
    /// Job `job` finished with `result`; `done` of the `total` selected jobs are finished.
    fn finished(&self, _job: usize, _result: &R, _done: usize, _total: usize) {}
    /// Asked before each job starts: `true` leaves the jobs not yet started unrun.
    fn stop_requested(&self) -> bool {
        false
    }
}

/// No observer.
impl<R> JobObserver<R> for () {}

/// Both observers: each sees every call; a stop request of either stops.
impl<R, A: JobObserver<R>, B: JobObserver<R>> JobObserver<R> for (A, B) {
    fn started(&self, job: usize) {
        self.0.started(job);
        self.1.started(job);
    }
    fn finished(&self, job: usize, result: &R, done: usize, total: usize) {
        self.0.finished(job, result, done, total);
        self.1.finished(job, result, done, total);
    }
    fn stop_requested(&self) -> bool {
        self.0.stop_requested() || self.1.stop_requested()
    }
}

impl<R, O: JobObserver<R> + ?Sized> JobObserver<R> for &O {
    fn started(&self, job: usize) {
        (**self).started(job)
    }
    fn finished(&self, job: usize, result: &R, done: usize, total: usize) {
        (**self).finished(job, result, done, total)
    }
    fn stop_requested(&self) -> bool {
        (**self).stop_requested()
    }
}

/// A progress callback as an observer: `f(done, total)` after each job.
pub struct Progress<'a>(pub &'a (dyn Fn(usize, usize) + Sync));

impl<R> JobObserver<R> for Progress<'_> {
    fn finished(&self, _job: usize, _result: &R, done: usize, total: usize) {
        (self.0)(done, total)
    }
}

/// A slice K/N of a job list (1 ≤ K ≤ N): the jobs with index mod N = K − 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard, 1-based.
    pub k: usize,
    /// Number of shards.
    pub n: usize,
}

impl Shard {
    /// The whole list (1/1).
    pub const ALL: Shard = Shard { k: 1, n: 1 };

    /// Shard `k` of `n`, if 1 ≤ k ≤ n.
    pub fn new(k: usize, n: usize) -> Option<Shard> {
        (k >= 1 && k <= n).then_some(Shard { k, n })
    }

    /// Whether job `index` belongs to this shard (index mod N = K − 1).
    pub fn contains(&self, index: usize) -> bool {
        index % self.n == self.k - 1
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

/// The runner of a list of independent jobs (module docs).
pub struct Grid<'a> {
    pool: Option<rayon::ThreadPool>,
    shard: Shard,
    everywhere: Vec<usize>,
    done: Option<&'a (dyn Fn(usize) -> bool + Sync)>,
    limit: Option<usize>,
}

impl<'a> Grid<'a> {
    /// Every job, on the current rayon pool.
    pub fn current() -> Grid<'a> {
        Grid {
            pool: None,
            shard: Shard::ALL,
            everywhere: Vec::new(),
            done: None,
            limit: None,
        }
    }

    /// Every job, on a pool of `threads` threads of its own (0: rayon's default, one per core
    /// unless `RAYON_NUM_THREADS` says otherwise). Should the operating system refuse the
    /// threads, the jobs run on the current pool: the results are the same.
    pub fn threads(threads: usize) -> Grid<'a> {
        Grid {
            pool: rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .ok(),
            ..Grid::current()
        }
    }

    /// Only the jobs of `shard` (and those of [`Grid::in_every_shard`]).
    pub fn shard(self, shard: Shard) -> Self {
        Grid { shard, ..self }
    }

    /// Job `job` runs in every shard (a baseline each shard's results need).
    pub fn in_every_shard(mut self, job: usize) -> Self {
        self.everywhere.push(job);
        self
    }

    /// Skips the jobs for which `done(index)` is true (their results exist already).
    pub fn resume(self, done: &'a (dyn Fn(usize) -> bool + Sync)) -> Self {
        Grid {
            done: Some(done),
            ..self
        }
    }

    /// Runs at most `limit` jobs (the first of the selection), all when `None`.
    pub fn limit(self, limit: Option<usize>) -> Self {
        Grid { limit, ..self }
    }

    /// The indices of a list of `total` jobs that belong to the shard, in order (done or not).
    pub fn members(&self, total: usize) -> Vec<usize> {
        (0..total)
            .filter(|&i| self.shard.contains(i) || self.everywhere.contains(&i))
            .collect()
    }

    /// The indices of a list of `total` jobs that [`Grid::run`] starts, in order: the shard's,
    /// less those done, at most the limit.
    pub fn selected(&self, total: usize) -> Vec<usize> {
        let mut v: Vec<usize> = self
            .members(total)
            .into_iter()
            .filter(|&i| !self.done.is_some_and(|d| d(i)))
            .collect();
        if let Some(n) = self.limit {
            v.truncate(n);
        }
        v
    }

    /// Runs `f` on the grid's pool (work in parallel inside it uses that pool).
    pub fn install<T: Send>(&self, f: impl FnOnce() -> T + Send) -> T {
        match &self.pool {
            Some(p) => p.install(f),
            None => f(),
        }
    }

    /// Runs `f(index, &job)` for every selected job in parallel; returns one entry per job, in
    /// job order: `Some(result)` for a job that ran, `None` for one outside the selection or
    /// left unrun by a stop request. `observer` sees each job start and finish.
    pub fn run<J, R, F>(&self, jobs: &[J], observer: &dyn JobObserver<R>, f: F) -> Vec<Option<R>>
    where
        J: Sync,
        R: Send,
        F: Fn(usize, &J) -> R + Sync,
    {
        let selected = self.selected(jobs.len());
        let total = selected.len();
        let done = AtomicUsize::new(0);
        let ran: Vec<(usize, R)> = self.install(|| {
            selected
                .par_iter()
                .filter_map(|&i| {
                    if observer.stop_requested() {
                        return None;
                    }
                    observer.started(i);
                    let r = f(i, &jobs[i]);
                    let n = done.fetch_add(1, Ordering::SeqCst) + 1;
                    observer.finished(i, &r, n, total);
                    Some((i, r))
                })
                .collect()
        });
        let mut out: Vec<Option<R>> = (0..jobs.len()).map(|_| None).collect();
        for (i, r) in ran {
            out[i] = Some(r);
        }
        out
    }

    /// The results of the selected jobs, in job order (every job when the grid has no shard,
    /// resume or limit), with no observer.
    pub fn map<J, R, F>(&self, jobs: &[J], f: F) -> Vec<R>
    where
        J: Sync,
        R: Send,
        F: Fn(usize, &J) -> R + Sync,
    {
        self.run(jobs, &(), f).into_iter().flatten().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    #[test]
    fn results_come_in_job_order_whatever_the_thread_count() {
        let jobs: Vec<u64> = (0..200).collect();
        // A job whose cost varies, so that workers finish out of order.
        let f = |i: usize, &j: &u64| {
            let mut h = j;
            for _ in 0..(1000 * (i % 7)) {
                h = h.wrapping_mul(6364136223846793005).wrapping_add(1);
            }
            (i, h)
        };
        let one = Grid::threads(1).map(&jobs, f);
        let three = Grid::threads(3).map(&jobs, f);
        assert_eq!(one, three);
        assert_eq!(
            one.iter().map(|r| r.0).collect::<Vec<_>>(),
            (0..200).collect::<Vec<_>>()
        );
        assert_eq!(Grid::current().map(&jobs, f), one);
    }

    #[test]
    fn shards_resume_and_limit_select_the_jobs() {
        let g = Grid::current().shard(Shard::new(2, 3).unwrap());
        assert_eq!(g.members(8), [1, 4, 7]);
        let g = g.in_every_shard(0);
        assert_eq!(g.members(8), [0, 1, 4, 7]);
        let done = |i: usize| i == 4;
        let g = g.resume(&done);
        assert_eq!(g.selected(8), [0, 1, 7]);
        let g = g.limit(Some(2));
        assert_eq!(g.selected(8), [0, 1]);
        let out = g.map(&[10, 11, 12, 13, 14, 15, 16, 17], |_, &j| j);
        assert_eq!(out, [10, 11]);
        let all = Grid::current().run(&[1, 2, 3], &(), |i, &j| i * j);
        assert_eq!(all, [Some(0), Some(2), Some(6)]);
        assert_eq!(Shard::new(0, 3), None);
        assert_eq!(Shard::new(4, 3), None);
        assert_eq!(Shard::new(3, 3).unwrap().to_string(), "3/3");
        // The shards of a list partition it.
        for n in 1..5 {
            let mut seen = Vec::new();
            for k in 1..=n {
                seen.extend(Grid::current().shard(Shard::new(k, n).unwrap()).members(11));
            }
            seen.sort();
            assert_eq!(seen, (0..11).collect::<Vec<_>>());
        }
    }

    /// Counts starts and finishes; asks to stop once `after` jobs finished.
    struct StopAfter {
        after: usize,
        started: Mutex<Vec<usize>>,
        finished: Mutex<Vec<(usize, usize, usize)>>,
    }

    impl JobObserver<usize> for StopAfter {
        fn started(&self, job: usize) {
            self.started.lock().unwrap().push(job);
        }
        fn finished(&self, job: usize, result: &usize, done: usize, total: usize) {
            assert_eq!(*result, 10 * job);
            self.finished.lock().unwrap().push((job, done, total));
        }
        fn stop_requested(&self) -> bool {
            self.finished.lock().unwrap().len() >= self.after
        }
    }

    #[test]
    fn the_observer_sees_every_job_and_can_stop_the_rest() {
        let jobs: Vec<usize> = (0..6).collect();
        let obs = StopAfter {
            after: 3,
            started: Mutex::new(Vec::new()),
            finished: Mutex::new(Vec::new()),
        };
        // One thread: the jobs start in order, so the stop leaves exactly the last three.
        let out = Grid::threads(1).run(&jobs, &obs, |i, _| 10 * i);
        assert_eq!(out, [Some(0), Some(10), Some(20), None, None, None]);
        assert_eq!(*obs.started.lock().unwrap(), [0, 1, 2]);
        assert_eq!(
            *obs.finished.lock().unwrap(),
            [(0, 1, 6), (1, 2, 6), (2, 3, 6)]
        );
        // Resuming the rest gives the jobs left over, and together the whole list.
        let done = |i: usize| out[i].is_some();
        let rest = Grid::threads(2)
            .resume(&done)
            .run(&jobs, &(), |i, _| 10 * i);
        let whole: Vec<usize> = out
            .iter()
            .zip(&rest)
            .map(|(a, b)| a.or(*b).unwrap())
            .collect();
        assert_eq!(whole, Grid::current().map(&jobs, |i, _| 10 * i));
        assert_eq!(rest[..3], [None, None, None]);
        // A pair of observers: both see the jobs, either stops.
        let calls = AtomicUsize::new(0);
        let count = |_: usize, _: usize| {
            calls.fetch_add(1, Ordering::SeqCst);
        };
        let obs = StopAfter {
            after: 2,
            started: Mutex::new(Vec::new()),
            finished: Mutex::new(Vec::new()),
        };
        let pair = (Progress(&count), &obs);
        let out = Grid::threads(1).run(&jobs, &pair, |i, _| 10 * i);
        assert_eq!(out.iter().flatten().count(), 2);
        assert_eq!(calls.load(Ordering::SeqCst), 2);
    }
}
