//! Independent jobs on a few threads, their results in the jobs' order: what a job computes
//! never depends on the thread that ran it or on the others, so the results are the same bit
//! for bit for any number of threads.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// `f(0) … f(n − 1)` on up to `threads` threads (at least one), in index order; `finished`
/// is told after each job how many have finished.
pub fn map_indexed<T: Send>(
    n: usize,
    threads: usize,
    f: impl Fn(usize) -> T + Sync,
    finished: impl Fn(usize) + Sync,
) -> Vec<T> {
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<T>>> = (0..n).map(|_| Mutex::new(None)).collect();
    std::thread::scope(|s| {
        for _ in 0..threads.clamp(1, n.max(1)) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= n {
                    break;
                }
                let r = f(i);
                *crate::sync::lock(&slots[i]) = Some(r);
                finished(done.fetch_add(1, Ordering::Relaxed) + 1);
            });
        }
    });
    slots
        .into_iter()
        .map(|m| {
            m.into_inner()
                .unwrap_or_else(|e| e.into_inner())
                .expect("every index below n is taken by one thread, which fills its slot")
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_come_in_index_order_for_any_thread_count() {
        let one = map_indexed(37, 1, |i| (i * i) as f64 / 3.0, |_| {});
        for threads in [2, 3, 8, 100] {
            let count = AtomicUsize::new(0);
            let many = map_indexed(
                37,
                threads,
                |i| (i * i) as f64 / 3.0,
                |_| {
                    count.fetch_add(1, Ordering::Relaxed);
                },
            );
            assert_eq!(one, many);
            assert_eq!(count.load(Ordering::Relaxed), 37);
        }
        assert!(map_indexed(0, 4, |i| i, |_| {}).is_empty());
    }
}
