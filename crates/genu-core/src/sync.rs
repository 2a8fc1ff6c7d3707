//! The one lock helper. What genu keeps under its locks is a cache, a result slot or a
//! request — data that is valid in every state a panicking holder could leave it in — so a
//! poisoned lock's guard is taken rather than the panic passed on.

use std::sync::{Mutex, MutexGuard};

/// Locks `m`, taking the guard of a poisoned lock.
pub fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}
