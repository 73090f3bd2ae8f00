//! Deterministic parallel loops: fixed chunks, partial sums added in chunk order, so the same
//! input and thread count (indeed any thread count) give bit-identical results.

use rayon::prelude::*;

pub(crate) const CHUNK: usize = 2048;

/// Runs `f` on consecutive ranges covering `0..n` in parallel and returns the sum of its results
/// taken in range order.
pub(crate) fn par_sum<F>(n: usize, f: F) -> f64
where
    F: Fn(std::ops::Range<usize>) -> f64 + Sync,
{
    let nc = n.div_ceil(CHUNK);
    if nc <= 1 {
        return f(0..n);
    }
    let parts: Vec<f64> = (0..nc)
        .into_par_iter()
        .map(|c| f(c * CHUNK..((c + 1) * CHUNK).min(n)))
        .collect();
    parts.iter().sum()
}

/// Same as [`par_sum`] with several sums at once.
pub(crate) fn par_sum_n<const K: usize, F>(n: usize, f: F) -> [f64; K]
where
    F: Fn(std::ops::Range<usize>) -> [f64; K] + Sync,
{
    let nc = n.div_ceil(CHUNK);
    if nc <= 1 {
        return f(0..n);
    }
    let parts: Vec<[f64; K]> = (0..nc)
        .into_par_iter()
        .map(|c| f(c * CHUNK..((c + 1) * CHUNK).min(n)))
        .collect();
    let mut s = [0.0; K];
    for p in parts {
        for k in 0..K {
            s[k] += p[k];
        }
    }
    s
}

/// Runs `f` on consecutive ranges covering `0..n` in parallel.
pub(crate) fn par_for<F>(n: usize, f: F)
where
    F: Fn(std::ops::Range<usize>) + Sync,
{
    let nc = n.div_ceil(CHUNK);
    if nc <= 1 {
        f(0..n);
        return;
    }
    (0..nc)
        .into_par_iter()
        .for_each(|c| f(c * CHUNK..((c + 1) * CHUNK).min(n)));
}

/// A raw pointer that parallel loops use to write disjoint entries of one slice.
#[derive(Clone, Copy)]
pub(crate) struct Out<T>(pub *mut T);
unsafe impl<T> Send for Out<T> {}
unsafe impl<T> Sync for Out<T> {}

impl<T: Copy> Out<T> {
    pub fn new(s: &mut [T]) -> Self {
        Out(s.as_mut_ptr())
    }
    /// # Safety
    /// `i` is in bounds and no other thread touches entry `i` meanwhile.
    #[inline(always)]
    pub unsafe fn set(self, i: usize, v: T) {
        *self.0.add(i) = v;
    }
    /// # Safety
    /// As [`Out::set`].
    #[inline(always)]
    pub unsafe fn get(self, i: usize) -> T {
        *self.0.add(i)
    }
}
