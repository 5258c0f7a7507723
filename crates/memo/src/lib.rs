//! [`Memo`]: remembers the last few results of a costly, deterministic computation for the
//! life of the process, so instances of a unit in one process (a sweep's cases run by one
//! worker, a master's tests, the conformance tests' thousands of instances) pay a set-up
//! once per distinct input. Written here rather than taken from a caching crate because
//! what is needed is a dozen lines: a bounded list under a mutex, looked up by equality
//! (keys hold `f64`s, so no `Hash`), with the computation run outside the lock.

use std::sync::{Mutex, MutexGuard};

/// A bounded memo from `K` to `V`: the oldest entry goes when a new one does not fit.
pub struct Memo<K, V> {
    entries: Mutex<Vec<(K, V)>>,
    keep: usize,
}

impl<K: PartialEq, V: Clone> Memo<K, V> {
    /// A memo that keeps at most `keep` entries (usable in a `static`).
    pub const fn new(keep: usize) -> Self {
        Memo {
            entries: Mutex::new(Vec::new()),
            keep,
        }
    }

    fn lock(&self) -> MutexGuard<'_, Vec<(K, V)>> {
        // A poisoned lock only means another thread panicked while holding it; the list
        // is still a list of complete entries (entries are pushed whole).
        self.entries.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The remembered value for `key`, if any.
    pub fn get(&self, key: &K) -> Option<V> {
        self.lock()
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.clone())
    }

    /// The remembered value for `key`, or `make()`'s, remembered when it succeeds. Two
    /// threads missing at once both compute; the first result is kept (the computation
    /// is deterministic, so they are equal).
    pub fn get_or_try_insert_with<E>(
        &self,
        key: K,
        make: impl FnOnce() -> Result<V, E>,
    ) -> Result<V, E> {
        if let Some(v) = self.get(&key) {
            return Ok(v);
        }
        let value = make()?;
        let mut entries = self.lock();
        if !entries.iter().any(|(k, _)| *k == key) && self.keep > 0 {
            if entries.len() >= self.keep {
                entries.remove(0);
            }
            entries.push((key, value.clone()));
        }
        Ok(value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn remembers_computes_once_and_forgets_the_oldest() {
        let memo: Memo<f64, u32> = Memo::new(2);
        let calls = std::cell::Cell::new(0);
        let make = |v: u32| {
            calls.set(calls.get() + 1);
            Ok::<_, ()>(v)
        };
        assert_eq!(memo.get_or_try_insert_with(1.0, || make(10)), Ok(10));
        assert_eq!(memo.get_or_try_insert_with(1.0, || make(99)), Ok(10));
        assert_eq!(calls.get(), 1);
        memo.get_or_try_insert_with(2.0, || make(20)).unwrap();
        memo.get_or_try_insert_with(3.0, || make(30)).unwrap();
        assert_eq!(memo.get(&1.0), None, "the oldest entry went");
        assert_eq!(memo.get(&3.0), Some(30));
        // NaN never equals itself: never remembered as a hit, always computed.
        memo.get_or_try_insert_with(f64::NAN, || make(1)).unwrap();
        assert_eq!(memo.get(&f64::NAN), None);
    }

    #[test]
    fn a_failed_computation_is_not_remembered() {
        let memo: Memo<u8, u8> = Memo::new(4);
        assert_eq!(memo.get_or_try_insert_with(1, || Err("no")), Err("no"));
        assert_eq!(memo.get_or_try_insert_with(1, || Ok::<_, &str>(5)), Ok(5));
    }
}
