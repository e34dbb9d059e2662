//! Which instruction set the vectorised loops run on, chosen when the program runs.
//!
//! A loop written to be vectorised is ordinary Rust: a flat loop, branch-free (selects, not
//! jumps), with no bounds checks left inside, calling `#[inline(always)]` code.
//! [`vectorized!`] compiles it once per instruction set (inlined into a function built with
//! that set's target features) and runs the one [`Isa`] names: the widest the CPU has, or the
//! one `SONARFLOW_SIMD` asks for. The compiler never contracts a multiplication and an
//! addition into a fused one, nor reassociates, so every instruction set gives the same bits
//! as the scalar code; the tests of each loop hold every set this CPU runs to it.
//!
//! `SONARFLOW_SIMD`: `scalar` (the reference code, one element at a time), `baseline` (the
//! vectorised loops with the build's baseline instructions: SSE2 on x86-64, NEON on
//! AArch64), `avx2`, `avx512`, or `auto` (the default: the widest this CPU has). A set the
//! CPU lacks falls back to the widest it has, with a warning. With the cargo feature
//! `portable` (or on any other architecture) no x86-specific code is built: what an ARM
//! vehicle computer gets.

use std::fmt;
use std::sync::OnceLock;

/// An instruction set for the vectorised loops, narrowest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Isa {
    /// The scalar reference code, one element at a time.
    Scalar,
    /// The chunked loops with the build's baseline instructions.
    Baseline,
    /// x86-64 AVX2.
    Avx2,
    /// x86-64 AVX-512 (Foundation and Vector Length).
    Avx512,
}

impl fmt::Display for Isa {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Isa::Scalar => "scalar",
            Isa::Baseline => "baseline",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        })
    }
}

/// Whether this build has the x86-64 paths.
const X86: bool = cfg!(all(target_arch = "x86_64", not(feature = "portable")));

impl Isa {
    /// The widest set this CPU and build run.
    pub fn widest() -> Isa {
        #[cfg(all(target_arch = "x86_64", not(feature = "portable")))]
        {
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512vl")
            {
                return Isa::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return Isa::Avx2;
            }
        }
        Isa::Baseline
    }

    /// Every set this CPU and build run, narrowest first.
    pub fn available() -> Vec<Isa> {
        let widest = Isa::widest();
        [Isa::Scalar, Isa::Baseline, Isa::Avx2, Isa::Avx512]
            .into_iter()
            .filter(|&isa| isa <= widest)
            .collect()
    }

    /// A `SONARFLOW_SIMD` value.
    pub fn parse(value: &str) -> Result<Option<Isa>, String> {
        match value.trim().to_ascii_lowercase().as_str() {
            "" | "auto" => Ok(None),
            "scalar" => Ok(Some(Isa::Scalar)),
            "baseline" => Ok(Some(Isa::Baseline)),
            "avx2" if X86 => Ok(Some(Isa::Avx2)),
            "avx512" if X86 => Ok(Some(Isa::Avx512)),
            other => Err(format!(
                "SONARFLOW_SIMD={other:?} is not one of auto, scalar, baseline{}",
                if X86 { ", avx2, avx512" } else { "" }
            )),
        }
    }

    /// The set the program runs: `SONARFLOW_SIMD`'s, else the widest (read once).
    pub fn selected() -> Isa {
        static SELECTED: OnceLock<Isa> = OnceLock::new();
        *SELECTED.get_or_init(|| {
            let widest = Isa::widest();
            let asked = std::env::var("SONARFLOW_SIMD").unwrap_or_default();
            match Isa::parse(&asked) {
                Ok(None) => widest,
                Ok(Some(isa)) if isa <= widest => isa,
                Ok(Some(isa)) => {
                    tracing::warn!("SONARFLOW_SIMD={isa}: this CPU lacks it; using {widest}");
                    widest
                }
                Err(e) => {
                    tracing::warn!("{e}; using {widest}");
                    widest
                }
            }
        })
    }
}

/// Defines `fn name(isa: Isa, args…)`: the body, inlined into one function per instruction
/// set built with that set's target features, run as `isa` says. The body is ordinary Rust
/// written for the compiler to vectorise (a flat loop, branch-free, without bounds checks).
/// `isa` must be one this CPU runs ([`Isa::available`]); [`Isa::selected`] always is.
macro_rules! vectorized {
    ($(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$meta])*
        $vis fn $name(isa: $crate::simd::Isa, $($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn body($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(all(target_arch = "x86_64", not(feature = "portable")))]
            #[target_feature(enable = "avx512f,avx512vl,avx2")]
            fn avx512($($arg: $ty),*) $(-> $ret)? {
                body($($arg),*)
            }
            #[cfg(all(target_arch = "x86_64", not(feature = "portable")))]
            #[target_feature(enable = "avx2")]
            fn avx2($($arg: $ty),*) $(-> $ret)? {
                body($($arg),*)
            }
            match isa {
                #[cfg(all(target_arch = "x86_64", not(feature = "portable")))]
                // SAFETY: an `Isa::Avx512` is only made where the CPU has AVX-512F and VL
                // (`Isa::widest`, which `selected`, `available` and `with_isa` never exceed).
                $crate::simd::Isa::Avx512 => unsafe { avx512($($arg),*) },
                #[cfg(all(target_arch = "x86_64", not(feature = "portable")))]
                // SAFETY: as above, for AVX2.
                $crate::simd::Isa::Avx2 => unsafe { avx2($($arg),*) },
                _ => body($($arg),*),
            }
        }
    };
}
pub(crate) use vectorized;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simd_names_parse() {
        assert_eq!(Isa::parse("auto"), Ok(None));
        assert_eq!(Isa::parse(""), Ok(None));
        assert_eq!(Isa::parse(" Scalar "), Ok(Some(Isa::Scalar)));
        assert_eq!(Isa::parse("baseline"), Ok(Some(Isa::Baseline)));
        let err = Isa::parse("neon9").unwrap_err();
        assert!(err.contains("\"neon9\"") && err.contains("scalar"), "{err}");
        if X86 {
            assert_eq!(Isa::parse("avx512"), Ok(Some(Isa::Avx512)));
        } else {
            assert!(Isa::parse("avx2").is_err());
        }
        let all = Isa::available();
        assert_eq!(all[..2], [Isa::Scalar, Isa::Baseline]);
        assert_eq!(all.last(), Some(&Isa::widest()));
    }
}
