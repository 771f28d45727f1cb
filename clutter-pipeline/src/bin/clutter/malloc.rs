//! glibc malloc settings for the `clutter` process.
//!
//! Every frame allocates buffers of megabytes (depth planes, feature maps,
//! the class-score planes) and frees them again. glibc serves such blocks
//! with fresh `mmap`s and gives freed heap tops back to the kernel, so each
//! frame faults the same memory in anew (about 170 000 page faults per
//! `clutter pick`). Keeping freed memory in the process removes about
//! half of them; the crate's README gives the measured difference. The
//! library crates never change the allocator: a program embedding them
//! can make the same two calls (or set
//! `GLIBC_TUNABLES=glibc.malloc.mmap_max=0:glibc.malloc.trim_threshold=4294967295`).

/// Set to any value to leave glibc's defaults (for comparisons).
pub const KEEP_DEFAULTS_VAR: &str = "CLUTTER_MALLOC_DEFAULTS";

/// Large blocks from the heap instead of `mmap`, and freed memory kept
/// rather than trimmed; a no-op off glibc or with [`KEEP_DEFAULTS_VAR`] set.
/// Called first in `main`, before any other thread starts.
pub fn keep_freed_memory() {
    if std::env::var_os(KEEP_DEFAULTS_VAR).is_some() {
        return;
    }
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    glibc::set();
}

#[cfg(all(target_os = "linux", target_env = "gnu"))]
#[allow(unsafe_code)]
mod glibc {
    /// `mallopt` with the two settings (a rejected one leaves that default).
    pub fn set() {
        // SAFETY: `mallopt` only changes parameters of glibc's allocator
        // and is safe to call at any time; it is called before any other
        // thread exists. Its return value only reports a rejected value.
        unsafe {
            libc::mallopt(libc::M_MMAP_MAX, 0);
            libc::mallopt(libc::M_TRIM_THRESHOLD, libc::c_int::MAX);
        }
    }
}

#[cfg(all(test, target_os = "linux", target_env = "gnu"))]
mod tests {
    /// Minor page faults of this process so far (`/proc/self/stat`, field 10).
    fn minor_faults() -> u64 {
        let stat = std::fs::read_to_string("/proc/self/stat").unwrap();
        // The command name (field 2) is in parentheses and may hold spaces.
        let after_name = &stat[stat.rfind(')').unwrap() + 2..];
        after_name.split(' ').nth(7).unwrap().parse().unwrap()
    }

    /// Faults taken while a fresh `bytes`-sized buffer is written page by page.
    fn faults_writing(bytes: usize) -> u64 {
        let before = minor_faults();
        let mut buffer = vec![0u8; bytes];
        for i in (0..bytes).step_by(4096) {
            buffer[i] = 1;
        }
        std::hint::black_box(&buffer);
        drop(buffer);
        minor_faults() - before
    }

    #[test]
    fn a_freed_frame_sized_buffer_is_reused_without_faulting_again() {
        super::glibc::set();
        const BYTES: usize = 48 << 20; // a 40-plane class-score map of 640 × 480
        let first = faults_writing(BYTES);
        let again = faults_writing(BYTES);
        // Default glibc: both mmap fresh memory, ~12 000 faults each time.
        assert!(first > 5_000, "the first buffer faulted in {first} pages");
        assert!(again < first / 10, "the same buffer again: {again} faults (first {first})");
    }
}
