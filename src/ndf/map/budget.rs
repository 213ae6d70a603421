//! Process-wide byte budgets of the structures built from maps on first touch (the normal
//! index's tiles, the prefiltered pyramid's super-tiles): one per kind of structure, shared
//! by every map and material in the process.

use std::sync::atomic::{AtomicUsize, Ordering};

/// A limit and the bytes kept against it.
#[derive(Debug)]
pub struct MemoryBudget {
    limit: AtomicUsize,
    kept: AtomicUsize,
}

impl MemoryBudget {
    /// A budget of `limit` bytes, nothing kept.
    pub const fn new(limit: usize) -> Self {
        MemoryBudget {
            limit: AtomicUsize::new(limit),
            kept: AtomicUsize::new(0),
        }
    }

    /// Sets the limit, bytes (what is kept already stays).
    pub fn set_limit(&self, bytes: usize) {
        self.limit.store(bytes, Ordering::Relaxed);
    }

    /// The limit, bytes.
    pub fn limit(&self) -> usize {
        self.limit.load(Ordering::Relaxed)
    }

    /// Bytes kept.
    pub fn kept(&self) -> usize {
        self.kept.load(Ordering::Relaxed)
    }

    /// Whether the kept bytes are under the limit.
    pub fn has_room(&self) -> bool {
        self.kept() < self.limit()
    }

    /// Takes `bytes`; false (nothing taken) when they do not fit.
    pub fn reserve(&self, bytes: usize) -> bool {
        let limit = self.limit();
        self.kept
            .fetch_update(Ordering::AcqRel, Ordering::Acquire, |kept| {
                kept.checked_add(bytes).filter(|&k| k <= limit)
            })
            .is_ok()
    }

    /// Takes `bytes` whether or not they fit (a structure admitted by [`Self::has_room`]
    /// may pass the limit by its own size).
    pub fn take(&self, bytes: usize) {
        self.kept.fetch_add(bytes, Ordering::AcqRel);
    }

    /// Gives `bytes` back.
    pub fn release(&self, bytes: usize) {
        self.kept.fetch_sub(bytes, Ordering::AcqRel);
    }
}
