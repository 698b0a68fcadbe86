//! The instruction set this build was compiled for, against the CPU it runs
//! on. The repository's `.cargo/config.toml` builds for x86-64-v3 (AVX2,
//! FMA) so that the batch engine's lanes are fast (docs/PERFORMANCE.md);
//! a binary copied to an older CPU would die of an illegal instruction at
//! its first lane. [`unsupported`] lets a program say so in one line first.

/// How to build for the CPU at hand, ending each message of [`unsupported`].
macro_rules! way_out {
    () => {
        ", which this CPU lacks: build spherebot on it with \
         RUSTFLAGS=\"-C target-cpu=native\" cargo build --release (docs/PERFORMANCE.md)"
    };
}

/// `None` when this CPU has every vector extension the build was compiled
/// for; else the one-line error to print (`error: this build needs AVX2
/// and FMA (x86-64-v3), which this CPU lacks: ...`, with its newline). It
/// runs no instruction beyond baseline x86-64 before the answer is known
/// (CPUID and XGETBV on integers; the messages are constants, nothing is
/// formatted), so it is safe to call first in `main`, before any vector
/// code.
#[inline(never)]
#[cold]
pub fn unsupported() -> Option<&'static str> {
    #[cfg(target_arch = "x86_64")]
    {
        // The standard library's `is_x86_feature_detected!` answers `true`
        // at compile time for the features the build enables: the CPU is
        // asked directly instead.
        let has = x86::features();
        if cfg!(target_feature = "avx512f") && !has.avx512f {
            return Some(concat!(
                "error: this build needs AVX-512 (it targets CPUs like the one it was built on)",
                way_out!(),
                "\n"
            ));
        }
        if cfg!(target_feature = "avx2") && !has.avx2_fma {
            return Some(concat!(
                "error: this build needs AVX2 and FMA (x86-64-v3)",
                way_out!(),
                "\n"
            ));
        }
    }
    None
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod x86 {
    use std::arch::x86_64::{__cpuid, __cpuid_count, _xgetbv};

    /// What the CPU and the operating system support.
    pub(super) struct Features {
        /// AVX, AVX2, FMA, BMI1, BMI2, with the YMM state saved by the OS.
        pub avx2_fma: bool,
        /// AVX-512F with the ZMM and mask state saved by the OS.
        pub avx512f: bool,
    }

    /// CPUID leaves 1 and 7 and XCR0 (Intel SDM vol. 2A, CPUID; vol. 1 §13.3).
    #[inline(always)]
    pub(super) fn features() -> Features {
        let bit = |r: u32, b: u32| r & (1 << b) != 0;
        // SAFETY: CPUID exists on every x86-64 CPU (safe to call from Rust
        // 1.94 on; `unsafe` for the older toolchains of rust-version).
        #[allow(unused_unsafe)]
        let (max, one) = unsafe { (__cpuid(0).eax, __cpuid(1)) };
        if max < 7 || !bit(one.ecx, 27) || !bit(one.ecx, 28) {
            // No leaf 7, no OS-enabled XSAVE, or no AVX.
            return Features {
                avx2_fma: false,
                avx512f: false,
            };
        }
        // SAFETY: as above; leaf 7 exists (max ≥ 7), and XGETBV exists
        // where OSXSAVE (leaf 1, ECX bit 27) is set.
        #[allow(unused_unsafe)]
        let (seven, xcr0) = unsafe { (__cpuid_count(7, 0), _xgetbv(0)) };
        let ymm = xcr0 & 0b110 == 0b110;
        let zmm = xcr0 & 0b1110_0110 == 0b1110_0110;
        Features {
            avx2_fma: ymm
                && bit(one.ecx, 12)
                && bit(seven.ebx, 3)
                && bit(seven.ebx, 5)
                && bit(seven.ebx, 8),
            avx512f: zmm && bit(seven.ebx, 16),
        }
    }
}

#[cfg(test)]
mod tests {
    /// The machine that builds and tests a build runs it.
    #[test]
    fn the_build_machine_has_what_the_build_needs() {
        assert_eq!(super::unsupported(), None);
    }
}
