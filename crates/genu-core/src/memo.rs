//! The one weak-keyed memo: values computed from a shared object (a mesh) and a key, kept
//! process-wide so that the many models of a sweep, the app's runs and its 3D scenes share
//! them instead of computing them again. The values must be pure functions of the object
//! and the key: a memo never changes a result, only its cost.
//!
//! Each entry holds the object weakly: while the entry exists the object's allocation cannot
//! be reused by another object (a `Weak` keeps it), so an entry matches by address only the
//! object it was made for; an entry whose object has been dropped never answers and is
//! swept out on the next insertion.

use crate::sync::lock;
use std::sync::{Arc, Mutex, Weak};

/// One memoised value.
struct Entry<T, K, V> {
    owner: Weak<T>,
    address: usize,
    key: K,
    value: V,
}

/// A memo of `V`s per (object `T`, key `K`), holding at most `limit` entries (the least
/// recently used go first: a value asked for again and again stays while others come and go).
pub struct WeakMemo<T, K, V> {
    entries: Mutex<Vec<Entry<T, K, V>>>,
    limit: usize,
}

impl<T, K: PartialEq, V: Clone> WeakMemo<T, K, V> {
    /// An empty memo (usable in a `static`).
    pub const fn new(limit: usize) -> Self {
        WeakMemo {
            entries: Mutex::new(Vec::new()),
            limit,
        }
    }

    /// The value for `owner` and `key`, made by `make` (outside the memo's lock) when there
    /// is none.
    pub fn get(&self, owner: &Arc<T>, key: K, make: impl FnOnce() -> V) -> V {
        let address = Arc::as_ptr(owner) as *const () as usize;
        {
            let mut entries = lock(&self.entries);
            if let Some(i) = entries
                .iter()
                .position(|e| e.address == address && e.key == key && e.owner.strong_count() > 0)
            {
                // the most recently used last
                let e = entries.remove(i);
                let v = e.value.clone();
                entries.push(e);
                return v;
            }
        }
        let value = make();
        let mut entries = lock(&self.entries);
        entries.retain(|e| e.owner.strong_count() > 0);
        if entries.len() >= self.limit.max(1) {
            entries.remove(0);
        }
        entries.push(Entry {
            owner: Arc::downgrade(owner),
            address,
            key,
            value: value.clone(),
        });
        value
    }

    /// The number of entries whose object is alive.
    pub fn len(&self) -> usize {
        lock(&self.entries)
            .iter()
            .filter(|e| e.owner.strong_count() > 0)
            .count()
    }

    /// Whether no entry's object is alive.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::Cell;

    #[test]
    fn a_memo_answers_for_its_own_object_and_key_only() {
        let memo: WeakMemo<Vec<u8>, u8, usize> = WeakMemo::new(8);
        let made = Cell::new(0);
        let make = |n: usize| {
            made.set(made.get() + 1);
            n
        };
        let a = Arc::new(vec![1u8]);
        assert_eq!(memo.get(&a, 0, || make(10)), 10);
        assert_eq!(memo.get(&a, 0, || make(99)), 10);
        assert_eq!(memo.get(&a, 1, || make(11)), 11);
        assert_eq!(made.get(), 2);
        // another object, even with equal contents, is another entry
        let b = Arc::new(vec![1u8]);
        assert_eq!(memo.get(&b, 0, || make(20)), 20);
        // a dropped object's entries never answer, even if its address is reused
        drop(a);
        for k in 0..50 {
            let c = Arc::new(vec![k as u8]);
            assert_eq!(memo.get(&c, 0, || make(1000 + k)), 1000 + k);
        }
        assert!(memo.len() <= 8);
    }

    #[test]
    fn a_full_memo_drops_its_least_recently_used_entry() {
        let memo: WeakMemo<u8, u8, u8> = WeakMemo::new(2);
        let o = Arc::new(0u8);
        memo.get(&o, 1, || 1);
        memo.get(&o, 2, || 2);
        memo.get(&o, 3, || 3);
        assert_eq!(memo.len(), 2);
        assert_eq!(memo.get(&o, 1, || 100), 100);
        // 1 (just made) and 3 are held; 1 asked for again outlives 3 when 4 comes
        assert_eq!(memo.get(&o, 1, || 101), 100);
        memo.get(&o, 4, || 4);
        assert_eq!(memo.get(&o, 1, || 102), 100);
        assert_eq!(memo.get(&o, 3, || 103), 103);
    }
}
