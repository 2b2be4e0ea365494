//! The binary's allocator: mimalloc instead of the C library's `malloc`.
//!
//! Why: a batch (`convert a.hdr b.exr ...`) frees each probe's image and tables and
//! allocates the next probe's at once. glibc returns those large blocks to the kernel
//! (`munmap`) and takes fresh ones, which the kernel must fault in and zero again;
//! mimalloc can keep freed memory and hand it to the next probe. The 23 shared probes
//! in one command: 940 ms of CPU with glibc, 760 ms with mimalloc as set here, 0.44 s
//! and 0.40 s of wall time (docs/performance.md, "Session 13").
//!
//! A single conversion has no next probe, and memory it keeps only raises its peak
//! (the check renders after the cut has freed its tables). So by default freed
//! memory goes back at once ([`PURGE_DELAY`] 0) and arenas are committed on demand
//! (with mimalloc's eager commit, freed memory going back at once still left a
//! 78 MB peak on studio's `--no-check`); a batch then keeps freed memory
//! ([`keep_freed_memory`]). Peak resident set on the 3000x1500 studio probe, 256
//! lights, `--no-check` / with an uncached quick check: glibc 63 / 85 MB, mimalloc's
//! defaults 90 / 126-129 MB, as set here 65 / 86-87 MB. The library crate is not
//! affected: its tests and benchmarks use the system allocator.

use libmimalloc_sys::{mi_option_set, mi_option_t};

#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

// Places in mimalloc's `mi_option_t` (the same in mimalloc v2 and v3; the crate
// names only some of them).
const ARENA_EAGER_COMMIT: mi_option_t = 4;
const PURGE_DELAY: mi_option_t = 15;

/// Freed memory kept for reuse until the process ends (a purge delay of -1): for a
/// batch, whose next probe allocates what the last one freed. The batch then holds
/// the most it ever held at once (the two largest probes converting side by side),
/// not the sum of its probes. mimalloc's own delay, 10 ms, returned part of it between
/// probes: the 23 shared probes took 448 ms with it, 403 ms without (glibc 438 ms).
pub fn keep_freed_memory() {
    // SAFETY: sets one integer in mimalloc's option table, read at each purge.
    unsafe { mi_option_set(PURGE_DELAY, -1) }
}

/// Arenas committed on demand and freed memory returned at once. The first must be
/// set before mimalloc reserves its first arena, which it does while the process
/// starts, before `main`: so this runs as an ELF initialiser of priority 200 (under
/// 101 is the C library's; the standard library's own argument capture runs at 99),
/// ahead of mimalloc's initialiser, which has none.
#[cfg(target_os = "linux")]
extern "C" fn frugal_defaults() {
    // SAFETY: sets two integers in mimalloc's option table; it allocates nothing and is
    // valid before mimalloc's initialisation (an option is read when first needed).
    unsafe {
        mi_option_set(ARENA_EAGER_COMMIT, 0);
        mi_option_set(PURGE_DELAY, 0);
    }
}

#[cfg(target_os = "linux")]
#[used]
#[unsafe(link_section = ".init_array.00200")]
static FRUGAL_DEFAULTS: extern "C" fn() = frugal_defaults;
