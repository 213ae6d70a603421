//! Tables that depend only on a few parameters, kept for the whole process: a
//! [`TableCache`] builds the table of a key once and hands every later request for that key
//! the same table ([`Arc`]). Keys are exact (floats by their bit patterns), so a cached
//! table is the one a fresh computation gives, bit for bit.

use std::collections::HashMap;
use std::hash::Hash;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

/// Tables by key, each built once (see the module documentation).
///
/// No lock is held while a table is built (builds may use the thread pool, and a waiting
/// pool thread could stall it), so two threads asking for a new key at the same moment may
/// both build it; the first stored is kept and both get it. The cache only grows: an entry
/// is one table per distinct parameter set a process uses.
pub struct TableCache<K, V> {
    tables: Mutex<HashMap<K, Arc<V>>>,
    builds: AtomicUsize,
}

impl<K: Eq + Hash + Clone, V> Default for TableCache<K, V> {
    fn default() -> Self {
        TableCache {
            tables: Mutex::new(HashMap::new()),
            builds: AtomicUsize::new(0),
        }
    }
}

impl<K: Eq + Hash + Clone, V> TableCache<K, V> {
    /// The table of `key`: the cached one, or `build()`'s, stored for the next request.
    pub fn get_or_build(&self, key: &K, build: impl FnOnce() -> V) -> Arc<V> {
        if let Some(table) = self.lock().get(key) {
            return table.clone();
        }
        let built = Arc::new(build());
        self.builds.fetch_add(1, Ordering::Relaxed);
        self.lock().entry(key.clone()).or_insert(built).clone()
    }

    /// Whether the cache holds the table of `key`.
    pub fn contains(&self, key: &K) -> bool {
        self.lock().contains_key(key)
    }

    /// How many tables this cache has built.
    pub fn builds(&self) -> usize {
        self.builds.load(Ordering::Relaxed)
    }

    /// The map, also after a panic elsewhere (a table is inserted whole or not at all).
    fn lock(&self) -> MutexGuard<'_, HashMap<K, Arc<V>>> {
        self.tables.lock().unwrap_or_else(|e| e.into_inner())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_key_is_built_once_and_shared() {
        let cache: TableCache<u64, Vec<f64>> = TableCache::default();
        assert!(!cache.contains(&1));
        let a = cache.get_or_build(&1, || vec![1.0, 2.0]);
        let b = cache.get_or_build(&1, || unreachable!("built twice"));
        assert!(Arc::ptr_eq(&a, &b));
        assert!(cache.contains(&1) && !cache.contains(&2));
        let c = cache.get_or_build(&2, || vec![3.0]);
        assert_eq!(*c, [3.0]);
        assert!(cache.contains(&2));
        assert_eq!(cache.builds(), 2);
    }
}
