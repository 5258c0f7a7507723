//! [`Memo`]: remembers the last few results of a costly, deterministic computation for the
//! life of the process, so instances of a unit in one process (a sweep's cases run by one
//! worker, a master's tests, the conformance tests' thousands of instances) pay a set-up
//! once per distinct input. Written here rather than taken from a caching crate because
//! what is needed is a few dozen lines: a bounded list under a mutex, looked up by
//! equality (keys hold `f64`s, so no `Hash`), with each key's computation run under its own
//! lock, so that threads asking for the same key compute it once.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

/// One remembered value, or the place where it is being computed: a thread that asks for a
/// key another thread is computing waits for that result instead of computing it again
/// (a sweep runs the cases that share a wind field side by side on its threads).
type Slot<V> = Arc<Mutex<Option<V>>>;

/// A bounded memo from `K` to `V`: the oldest entry goes when a new one does not fit.
pub struct Memo<K, V> {
    entries: Mutex<Vec<(K, Slot<V>)>>,
    keep: usize,
    /// Listed in [`forget_all`]'s registry (at the first value remembered).
    registered: AtomicBool,
}

/// What [`forget_all`] needs of a memo.
trait Forget: Sync {
    fn forget(&self);
}

impl<K: Send, V: Send> Forget for Memo<K, V> {
    fn forget(&self) {
        // Taken out under the lock, dropped after it: a value's destructor runs unlocked.
        let entries = std::mem::take(&mut *lock(&self.entries));
        drop(entries);
    }
}

/// Every memo of this copy of the crate that has remembered something.
static REGISTRY: Mutex<Vec<&'static dyn Forget>> = Mutex::new(Vec::new());

/// Forgets what every memo remembers (values still used elsewhere live on with their
/// users). A unit library calls it when it is unloaded (`vbww_fmi::export_fmu!`): memos are
/// statics, which Rust never drops, so without it what they held would stay allocated in
/// the host after the library's code is gone, at every load (a master that loads an FMU per
/// run, as fmpy's `simulate_fmu` does, lost 120 MB a run to the remembered wind and wave
/// fields).
pub fn forget_all() {
    let memos: Vec<&'static dyn Forget> = lock(&REGISTRY).clone();
    for memo in memos {
        memo.forget();
    }
}

/// A lock whose holder panicked still guards a complete value or none (values are stored
/// whole), so poisoning is ignored.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl<K: PartialEq + Send + 'static, V: Clone + Send + 'static> Memo<K, V> {
    /// A memo that keeps at most `keep` entries (a `static`: the methods take `&'static
    /// self`, so that [`forget_all`] can reach every memo).
    pub const fn new(keep: usize) -> Self {
        Memo {
            entries: Mutex::new(Vec::new()),
            keep,
            registered: AtomicBool::new(false),
        }
    }

    /// The number of values remembered now.
    pub fn len(&'static self) -> usize {
        lock(&self.entries).len()
    }

    /// Whether nothing is remembered now.
    pub fn is_empty(&'static self) -> bool {
        self.len() == 0
    }

    fn slot(&'static self, key: &K) -> Option<Slot<V>> {
        lock(&self.entries)
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, slot)| Arc::clone(slot))
    }

    /// The remembered value for `key`, if any (waiting while another thread computes it).
    pub fn get(&'static self, key: &K) -> Option<V> {
        let slot = self.slot(key)?;
        let value = lock(&slot).clone();
        value
    }

    /// The remembered value for `key`, or `make()`'s, remembered when it succeeds. A thread
    /// that asks for a key being computed waits for it; a failed computation is not
    /// remembered (the next caller tries again).
    pub fn get_or_try_insert_with<E>(
        &'static self,
        key: K,
        make: impl FnOnce() -> Result<V, E>,
    ) -> Result<V, E> {
        self.get_or_try_insert_with_if(key, make, |_| true)
    }

    /// As [`Memo::get_or_try_insert_with`], but a new value is remembered only when
    /// `remember(&value)` says so (e.g. not a field of gigabytes, which would outlive the
    /// instance that needed it).
    pub fn get_or_try_insert_with_if<E>(
        &'static self,
        key: K,
        make: impl FnOnce() -> Result<V, E>,
        remember: impl FnOnce(&V) -> bool,
    ) -> Result<V, E> {
        if self.keep == 0 {
            return make();
        }
        if !self.registered.swap(true, Ordering::AcqRel) {
            lock(&REGISTRY).push(self);
        }
        let slot = {
            let mut entries = lock(&self.entries);
            match entries.iter().find(|(k, _)| *k == key) {
                Some((_, slot)) => Arc::clone(slot),
                None => {
                    if entries.len() >= self.keep {
                        entries.remove(0);
                    }
                    let slot: Slot<V> = Arc::new(Mutex::new(None));
                    entries.push((key, Arc::clone(&slot)));
                    slot
                }
            }
        };
        // The list is unlocked: other keys are looked up and computed meanwhile; this key's
        // callers queue on its slot.
        let mut value = lock(&slot);
        if let Some(v) = value.as_ref() {
            return Ok(v.clone());
        }
        match make() {
            Ok(v) if remember(&v) => {
                *value = Some(v.clone());
                Ok(v)
            }
            other => {
                drop(value);
                lock(&self.entries).retain(|(_, s)| !Arc::ptr_eq(s, &slot));
                other
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn remembers_computes_once_and_forgets_the_oldest() {
        static MEMO: Memo<f64, u32> = Memo::new(2);
        let memo = &MEMO;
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
    fn a_value_refused_by_the_predicate_is_returned_but_not_remembered() {
        static MEMO: Memo<u8, u32> = Memo::new(4);
        let memo = &MEMO;
        assert_eq!(
            memo.get_or_try_insert_with_if(1, || Ok::<_, ()>(1_000_000), |v| *v < 1000),
            Ok(1_000_000)
        );
        assert_eq!(memo.get(&1), None);
        assert_eq!(
            memo.get_or_try_insert_with_if(2, || Ok::<_, ()>(7), |v| *v < 1000),
            Ok(7)
        );
        assert_eq!(memo.get(&2), Some(7));
    }

    #[test]
    fn threads_asking_for_one_key_at_once_compute_it_once() {
        static MEMO: Memo<u8, u32> = Memo::new(2);
        let memo = &MEMO;
        let calls = std::sync::atomic::AtomicUsize::new(0);
        std::thread::scope(|scope| {
            for _ in 0..4 {
                scope.spawn(|| {
                    let v = memo.get_or_try_insert_with(9, || {
                        calls.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                        std::thread::sleep(std::time::Duration::from_millis(100));
                        Ok::<_, ()>(42)
                    });
                    assert_eq!(v, Ok(42));
                });
            }
        });
        assert_eq!(calls.load(std::sync::atomic::Ordering::SeqCst), 1);
    }

    #[test]
    fn a_failed_computation_is_not_remembered() {
        static MEMO: Memo<u8, u8> = Memo::new(4);
        let memo = &MEMO;
        assert_eq!(memo.get_or_try_insert_with(1, || Err("no")), Err("no"));
        assert_eq!(memo.get_or_try_insert_with(1, || Ok::<_, &str>(5)), Ok(5));
    }
}
