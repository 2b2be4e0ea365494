//! The binary's allocator: mimalloc instead of the C library's `malloc`.
//!
//! Why: a batch (`convert a.hdr b.exr ...`) frees each probe's image and tables and
//! allocates the next probe's at once. glibc returns those large blocks to the kernel
//! (`munmap`) and takes fresh ones, which the kernel must fault in and zero again;
//! mimalloc can keep freed memory and hand it to the next probe. The 23 shared probes
//! in one command ran 5-12% faster in each of five paired, interleaved runs
//! (docs/performance.md, "Session 13"), and peaked at 134-164 MB instead of glibc's
//! 100-106 MB: what a batch keeps is what it will reuse.
//!
//! A single conversion has no next probe, and memory it keeps only raises its peak
//! (the check renders after the cut has freed its tables). So by default freed
//! memory goes back at once ([`PURGE_DELAY`] 0) and arenas are committed on demand
//! (with eager commit, freed memory going back at once still left a 79 MB peak on
//! studio's `--no-check`); a batch then keeps freed memory ([`keep_freed_memory`]).
//! Peak resident set on the 3000x1500 studio probe, 256 lights, `--no-check` / with
//! an uncached quick check: glibc 63 / 85 MB, mimalloc's defaults 89-91 / 126-129 MB,
//! as set here 64-65 / 86-87 MB. These defaults are only set on Linux (elsewhere
//! mimalloc keeps its own), and `MIMALLOC_ARENA_EAGER_COMMIT` and
//! `MIMALLOC_PURGE_DELAY` in the environment still override them. The library crate
//! is not affected: its tests and benchmarks use the system allocator. Built without
//! the default cargo feature `mimalloc`, the binary uses the system allocator too.

use libmimalloc_sys::{mi_option_set, mi_option_set_default, mi_option_t};

#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

// Places in mimalloc's `mi_option_t` (the same in mimalloc v2 and v3; the crate
// names only some of them).
const ARENA_EAGER_COMMIT: mi_option_t = 4;
const PURGE_DELAY: mi_option_t = 15;

/// Freed memory kept for reuse until the process ends (a purge delay of -1), unless
/// `MIMALLOC_PURGE_DELAY` says otherwise: for a batch, whose next probe allocates
/// what the last one freed. The 23 shared probes,
/// 15 runs interleaved: 455 ms kept to the end, 468 ms with a delay of 1000 ms
/// (mimalloc v3's own), 507 ms with 100 ms, 545 ms returned at once (glibc: 516 ms);
/// peaks 134-153, 146-158, 121-138 and 75-86 MB (glibc 100-106).
pub fn keep_freed_memory() {
    if std::env::var_os("MIMALLOC_PURGE_DELAY").is_some() {
        return;
    }
    // SAFETY: sets one integer in mimalloc's option table, read at each purge.
    unsafe { mi_option_set(PURGE_DELAY, -1) }
}

/// Arenas committed on demand and freed memory returned at once, as defaults (the
/// environment's `MIMALLOC_*` still wins). The first must be set before mimalloc
/// reserves its first arena, which it does while the process starts, before `main`:
/// so this runs as an ELF initialiser of priority 200 (up to 100 is the C library's;
/// the standard library's own argument capture runs at 99). mimalloc's own
/// initialiser has no priority when its C code is built with gcc, so it runs later;
/// built with clang it has 101 and runs first, but it reads neither option before
/// the first arena is reserved.
#[cfg(target_os = "linux")]
extern "C" fn frugal_defaults() {
    // SAFETY: sets two integers in mimalloc's option table (unless an option was
    // already read); it allocates nothing, takes no lock, and is valid before
    // mimalloc's initialisation.
    unsafe {
        mi_option_set_default(ARENA_EAGER_COMMIT, 0);
        mi_option_set_default(PURGE_DELAY, 0);
    }
}

#[cfg(target_os = "linux")]
#[used]
#[unsafe(link_section = ".init_array.00200")]
static FRUGAL_DEFAULTS: extern "C" fn() = frugal_defaults;
