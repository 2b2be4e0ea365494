//! Large zeroed buffers (decoded images, summed-area tables) backed by huge pages.
//!
//! A fresh 36 MB table costs 9 000 page faults with 4 KiB pages, and those faults
//! (with the kernel's bookkeeping around them) can cost more than filling the table
//! (docs/performance.md has the measurement). Linux's transparent huge pages are
//! often set to `madvise`, so we ask for them: 2 MiB pages make it 18 faults.
//! Elsewhere this is a plain zeroed `Vec`.

/// Buffers smaller than this are left to the allocator's normal pages.
const MIN_BYTES: usize = 4 << 20;

/// `vec![zero; len]`, with huge pages requested when the buffer is large.
///
/// `zero` must be the all-zero bit pattern (0.0, [0.0; 3], 0u32...): the standard
/// library then asks the allocator for zeroed memory (`calloc`; the binary's mimalloc,
/// src/allocator.rs, likewise), which comes as untouched pages when fresh, so the
/// advice is given before the first write faults them in.
pub(crate) fn zeroed<T: Clone>(zero: T, len: usize) -> Vec<T> {
    let v = vec![zero; len];
    advise_huge_pages(&v);
    v
}

#[cfg(target_os = "linux")]
fn advise_huge_pages<T>(v: &[T]) {
    const HUGE: usize = 2 << 20;
    let bytes = std::mem::size_of_val(v);
    if bytes < MIN_BYTES {
        return;
    }
    let start = v.as_ptr() as usize;
    let (first, last) = (start.next_multiple_of(HUGE), (start + bytes) / HUGE * HUGE);
    if last > first {
        // SAFETY: [first, last) lies inside `v`'s allocation; MADV_HUGEPAGE only
        // changes how the kernel backs those pages, never their contents. A failure
        // (THP disabled, old kernel) leaves normal pages, so its result is ignored.
        unsafe {
            libc::madvise(first as *mut libc::c_void, last - first, libc::MADV_HUGEPAGE);
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn advise_huge_pages<T>(_: &[T]) {}

#[cfg(test)]
mod tests {
    #[test]
    fn zeroed_is_zero_at_any_size() {
        for len in [0, 1, 1000, (super::MIN_BYTES / 8) + 12345] {
            let v = super::zeroed(0f64, len);
            assert_eq!(v.len(), len);
            assert!(v.iter().all(|&x| x == 0.0));
        }
    }
}
