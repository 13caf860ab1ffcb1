//! One gradient buffer per worker thread, for the critics' updates.
//!
//! A critic's gradient lives only between its backward pass and its Adam step, which runs layer
//! by layer inside that pass ([`super::critic::backward`]). Writing it into a per-critic arena
//! would add `K` member-sized buffers (0.5 MB each for a 400×300 critic) to the update's working
//! set, which already exceeds the caches; a buffer per thread, reused by every critic that
//! thread updates, is written and read while it is still in cache. The arithmetic is the same:
//! every gradient element a layer has is overwritten by its backward pass, and the padding
//! between layers is never written, so it stays zero.

use std::sync::{Mutex, MutexGuard};

/// Per-thread gradient buffers of one member length.
#[derive(Debug, Default)]
pub struct GradScratch {
    len: usize,
    buffers: Vec<Mutex<Vec<f32>>>,
}

impl GradScratch {
    /// Buffers of `len` floats (created as threads ask for them).
    pub fn new(len: usize) -> Self {
        GradScratch {
            len,
            buffers: Vec::new(),
        }
    }

    /// Makes sure there is a buffer for every thread of the current rayon pool.
    pub fn ensure_threads(&mut self) {
        let threads = rayon::current_num_threads().max(1);
        let len = self.len;
        if self.buffers.len() < threads {
            self.buffers.resize_with(threads, || Mutex::new(vec![0.0; len]));
        }
    }

    /// The calling thread's buffer (a thread outside the pool shares the first). Each thread
    /// takes its own, so the lock is never contended inside one pool.
    pub fn for_this_thread(&self) -> MutexGuard<'_, Vec<f32>> {
        assert!(!self.buffers.is_empty(), "ensure_threads first");
        let i = rayon::current_thread_index().unwrap_or(0) % self.buffers.len();
        self.buffers[i].lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl Clone for GradScratch {
    /// A clone gets fresh buffers: their contents never outlive one update.
    fn clone(&self) -> Self {
        GradScratch::new(self.len)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_pool_thread_gets_a_zeroed_buffer_of_the_member_length() {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
        pool.install(|| {
            let mut s = GradScratch::new(7);
            s.ensure_threads();
            assert_eq!(s.buffers.len(), 3);
            rayon::broadcast(|_| {
                let b = s.for_this_thread();
                assert_eq!(b.len(), 7);
                assert!(b.iter().all(|&x| x == 0.0));
            });
        });
        let s = GradScratch::new(4);
        assert!(s.clone().buffers.is_empty());
    }
}
