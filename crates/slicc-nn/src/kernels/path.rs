//! Which instruction set the kernels run on: the best this CPU has, unless `SLICC_KERNELS`
//! (or [`select`]) names another it has. Every path computes the same bits (each kernel's
//! tests run every path the CPU has on the same inputs), so the choice changes speed only: it
//! lets a machine with AVX-512 measure and test the AVX2 path, and one with AVX2 the portable
//! one.

use std::sync::atomic::{AtomicU8, Ordering};

/// The environment variable that chooses the path at start (`avx512`, `avx2` or `portable`).
pub const ENV_VAR: &str = "SLICC_KERNELS";

/// One instruction-set path of the kernels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum KernelPath {
    /// AVX-512 (F and VL) with AVX2 and FMA: 16 lanes, 32 vector registers.
    Avx512,
    /// AVX2 with FMA: 8 lanes, 16 vector registers.
    Avx2,
    /// Baseline x86-64 (SSE2), or whatever the target has elsewhere; `mul_add` is then a call
    /// to the C library's `fmaf` where the CPU has no FMA (slow: `docs/performance.md`).
    Portable,
}

impl KernelPath {
    /// Every path, fastest first.
    pub const ALL: [KernelPath; 3] = [KernelPath::Avx512, KernelPath::Avx2, KernelPath::Portable];

    /// The name `SLICC_KERNELS` takes, and `slicc bench` and `timing.csv` print.
    pub fn name(self) -> &'static str {
        match self {
            KernelPath::Avx512 => "avx512",
            KernelPath::Avx2 => "avx2",
            KernelPath::Portable => "portable",
        }
    }

    /// The path named `name` (see [`KernelPath::name`]; case and `-`/`_` are ignored).
    pub fn from_name(name: &str) -> Option<Self> {
        let norm: String = name
            .trim()
            .chars()
            .filter(|c| !matches!(c, '-' | '_'))
            .collect::<String>()
            .to_ascii_lowercase();
        Self::ALL.into_iter().find(|p| p.name() == norm)
    }

    /// Whether this CPU can run the path.
    pub fn is_available(self) -> bool {
        match self {
            #[cfg(target_arch = "x86_64")]
            KernelPath::Avx512 => {
                std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512vl")
                    && KernelPath::Avx2.is_available()
            }
            #[cfg(target_arch = "x86_64")]
            KernelPath::Avx2 => {
                std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
            }
            #[cfg(not(target_arch = "x86_64"))]
            KernelPath::Avx512 | KernelPath::Avx2 => false,
            KernelPath::Portable => true,
        }
    }

    /// The paths this CPU can run, fastest first.
    pub fn available() -> Vec<Self> {
        Self::ALL.into_iter().filter(|p| p.is_available()).collect()
    }

    /// The fastest path this CPU can run.
    pub fn best() -> Self {
        Self::ALL
            .into_iter()
            .find(|p| p.is_available())
            .unwrap_or(KernelPath::Portable)
    }

    fn code(self) -> u8 {
        match self {
            KernelPath::Avx512 => 1,
            KernelPath::Avx2 => 2,
            KernelPath::Portable => 3,
        }
    }
}

impl std::fmt::Display for KernelPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The selected path's code ([`KernelPath::code`]); 0 until the first kernel call or
/// [`select`].
static SELECTED: AtomicU8 = AtomicU8::new(0);

/// The path the kernels run on. Chosen on first use: `SLICC_KERNELS` if it names a path this
/// CPU has, else the best (the command line and the Python module call [`select_from_env`]
/// first, so a bad value is refused there with a message rather than passed over).
#[inline]
pub fn selected() -> KernelPath {
    match SELECTED.load(Ordering::Relaxed) {
        1 => KernelPath::Avx512,
        2 => KernelPath::Avx2,
        3 => KernelPath::Portable,
        _ => {
            let path = from_env().ok().flatten().unwrap_or_else(KernelPath::best);
            SELECTED.store(path.code(), Ordering::Relaxed);
            path
        }
    }
}

/// Runs the kernels on `path` from now on. Refused, with what this CPU has, if it cannot run
/// it. (Safe at any time: every path gives the same bits.)
pub fn select(path: KernelPath) -> Result<KernelPath, String> {
    if !path.is_available() {
        let have: Vec<&str> = KernelPath::available()
            .into_iter()
            .map(KernelPath::name)
            .collect();
        return Err(format!(
            "kernel path `{path}` needs instructions this CPU lacks; it can run: {}",
            have.join(", ")
        ));
    }
    SELECTED.store(path.code(), Ordering::Relaxed);
    Ok(path)
}

/// Selects the path `SLICC_KERNELS` names, or the best if it is unset or empty; refuses a
/// value that names no path, or one this CPU cannot run, saying what it can.
pub fn select_from_env() -> Result<KernelPath, String> {
    match from_env()? {
        Some(path) => select(path).map_err(|e| format!("{ENV_VAR}={}: {e}", path.name())),
        None => select(KernelPath::best()),
    }
}

/// The path `SLICC_KERNELS` names (`None` if unset or empty).
fn from_env() -> Result<Option<KernelPath>, String> {
    let Some(value) = std::env::var_os(ENV_VAR) else {
        return Ok(None);
    };
    let value = value.to_string_lossy();
    if value.trim().is_empty() {
        return Ok(None);
    }
    match KernelPath::from_name(&value) {
        Some(path) => Ok(Some(path)),
        None => {
            let shown: String = value.chars().take(40).collect();
            Err(format!(
                "{ENV_VAR}={shown:?} names no kernel path: use avx512, avx2 or portable (or \
                 unset it for the best this CPU has: {})",
                KernelPath::best()
            ))
        }
    }
}

/// The paths a test of every path runs, telling the test output which ran and which this
/// CPU lacks (`crate::say_path`).
#[cfg(test)]
pub(crate) fn for_test(test: &str) -> Vec<KernelPath> {
    for path in KernelPath::ALL {
        crate::say_path(test, path.is_available(), path.name());
    }
    KernelPath::available()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_the_portable_path_is_always_there() {
        for p in KernelPath::ALL {
            assert_eq!(KernelPath::from_name(p.name()), Some(p));
        }
        assert_eq!(KernelPath::from_name(" AVX-512 "), Some(KernelPath::Avx512));
        assert_eq!(KernelPath::from_name("AVX_2"), Some(KernelPath::Avx2));
        assert_eq!(KernelPath::from_name("sse"), None);
        assert!(KernelPath::Portable.is_available());
        assert_eq!(KernelPath::available()[0], KernelPath::best());
        // A path the CPU has is kept once selected; the best is one of them.
        assert!(select(KernelPath::best()).is_ok());
        assert_eq!(selected(), KernelPath::best());
    }
}
