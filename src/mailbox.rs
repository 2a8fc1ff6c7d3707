//! A one-slot mailbox between the app's thread and a worker: the newest request replaces one
//! not yet taken (a dragged slider asks for many runs; only the last matters), and the worker
//! waits for the next without spinning.

use genu_core::sync::lock;
use std::sync::{Condvar, Mutex};

/// The newest request not yet taken (see the module doc).
#[derive(Debug)]
pub struct Latest<T> {
    slot: Mutex<Option<T>>,
    wake: Condvar,
}

impl<T> Default for Latest<T> {
    fn default() -> Self {
        Latest {
            slot: Mutex::new(None),
            wake: Condvar::new(),
        }
    }
}

impl<T> Latest<T> {
    /// Posts `request`, replacing one not yet taken, and wakes the worker.
    pub fn post(&self, request: T) {
        *lock(&self.slot) = Some(request);
        self.wake.notify_one();
    }

    /// Waits for a request and takes it.
    pub fn take(&self) -> T {
        let mut slot = lock(&self.slot);
        loop {
            if let Some(x) = slot.take() {
                return x;
            }
            slot = self.wake.wait(slot).unwrap_or_else(|e| e.into_inner());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    /// Two posts before a take leave the second; a worker waiting takes what is posted later.
    #[test]
    fn the_newest_request_is_taken() {
        let m = Latest::default();
        m.post(1);
        m.post(2);
        assert_eq!(m.take(), 2);
        let m = Arc::new(Latest::default());
        let worker = {
            let m = m.clone();
            std::thread::spawn(move || m.take())
        };
        std::thread::sleep(std::time::Duration::from_millis(20));
        m.post(7);
        assert_eq!(worker.join().unwrap(), 7);
    }
}
