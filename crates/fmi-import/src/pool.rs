//! [`FmuPool`]: FMUs opened once and shared by many instances, e.g. by the cases of a sweep.
//!
//! Opening an FMU unpacks it into a fresh folder and loads that folder's copy of its
//! library, so every open is a new copy: its statics start empty and are lost at unload
//! (a unit that remembers a costly set-up, such as a fitted model or a generated field,
//! for its next instance gets no benefit across opens). A pool keeps one open `Fmu` per
//! file, so consecutive instances run in one loaded copy, as they would in a master that
//! instantiates an FMU many times.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::SystemTime;

use crate::error::ImportError;
use crate::fmu::Fmu;

/// What identifies one version of a `.fmu` file: a file rewritten in place (a repack) is
/// opened again.
#[derive(Debug, Clone, PartialEq, Eq)]
struct FileVersion {
    path: PathBuf,
    len: u64,
    modified: Option<SystemTime>,
}

impl FileVersion {
    fn of(path: &Path) -> Result<FileVersion, ImportError> {
        let io = |source| ImportError::Io {
            path: path.to_owned(),
            action: "read the FMU's file metadata",
            source,
        };
        let meta = std::fs::metadata(path).map_err(io)?;
        Ok(FileVersion {
            path: path.canonicalize().map_err(io)?,
            len: meta.len(),
            modified: meta.modified().ok(),
        })
    }
}

/// Opened FMUs shared between instances (see the module docs). An FMU that declares
/// `canBeInstantiatedOnlyOncePerProcess="true"` is never shared: each request opens a
/// fresh copy, as without a pool. Dropping the pool drops its `Fmu`s; instances still alive
/// keep their library and folder until they are freed.
#[derive(Debug, Default)]
pub struct FmuPool {
    open: Mutex<Vec<(FileVersion, Arc<Fmu>)>>,
}

impl FmuPool {
    /// An empty pool (its FMUs are opened with [`Fmu::open`]'s defaults).
    pub fn new() -> FmuPool {
        FmuPool::default()
    }

    /// The open `Fmu` of `path`, opened now if the pool has none for this version of the
    /// file (or if the FMU may not be shared).
    pub fn open(&self, path: impl AsRef<Path>) -> Result<Arc<Fmu>, ImportError> {
        let path = path.as_ref();
        let version = FileVersion::of(path)?;
        // A poisoned lock holds complete entries only (they are pushed whole).
        let lock = || self.open.lock().unwrap_or_else(|p| p.into_inner());
        if let Some((_, fmu)) = lock().iter().find(|(v, _)| *v == version) {
            return Ok(Arc::clone(fmu));
        }
        // Opened outside the lock: unpacking and loading take a while, and other files'
        // requests need not wait. Two threads opening one file at once keep the first.
        let fmu = Arc::new(Fmu::open(path)?);
        if fmu
            .model_description()
            .co_simulation
            .can_be_instantiated_only_once_per_process
        {
            return Ok(fmu);
        }
        let mut open = lock();
        if let Some((_, first)) = open.iter().find(|(v, _)| *v == version) {
            return Ok(Arc::clone(first));
        }
        open.retain(|(v, _)| v.path != version.path);
        open.push((version, Arc::clone(&fmu)));
        Ok(fmu)
    }

    /// The pool of this process while anyone holds it, else a new one: a program that runs
    /// several studies one after another (`vbww paper`: a sweep per figure) holds it for its
    /// whole run, so every sweep's executor, asking here, shares one pool and the units stay
    /// loaded between the sweeps; once the last holder drops it, the libraries unload and
    /// the unpack folders go.
    pub fn process_shared() -> Arc<FmuPool> {
        static SHARED: Mutex<std::sync::Weak<FmuPool>> = Mutex::new(std::sync::Weak::new());
        let mut shared = SHARED.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(pool) = shared.upgrade() {
            return pool;
        }
        let pool = Arc::new(FmuPool::new());
        *shared = Arc::downgrade(&pool);
        pool
    }

    /// How many files the pool holds open.
    pub fn len(&self) -> usize {
        self.open.lock().unwrap_or_else(|p| p.into_inner()).len()
    }

    /// Whether the pool holds nothing open.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

// The pool is handed to a sweep's worker threads.
const _: () = {
    const fn shared_between_threads<T: Send + Sync>() {}
    shared_between_threads::<FmuPool>();
};
