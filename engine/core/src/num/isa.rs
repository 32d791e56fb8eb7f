//! The instruction sets the hot loops are compiled for: [`Isa`] (detected
//! at run time) and [`per_isa!`], which compiles one body once per
//! instruction set. Every copy computes the same bits (docs/performance.md,
//! "Lanes"), so which one runs changes the speed, never the numbers.

/// Defines a function three times with one body: `$base` for the build's
/// baseline, `$avx2` compiled with AVX2 and `$avx512` with AVX-512 (F, DQ,
/// VL) enabled. `avx512f` implies the `fma` feature, but rustc never
/// contracts `a * b + c` into a fused multiply-add (there is no fast-math)
/// and nothing reassociates, so the three compute the same bits. The copies
/// are `unsafe` to call: only where [`Isa::available`] says the processor
/// has their features.
macro_rules! per_isa {
    (
        $(#[$doc:meta])*
        fn $base:ident / $avx2:ident / $avx512:ident [$($gen:tt)*] ($($args:tt)*) -> $ret:ty $body:block
    ) => {
        $(#[$doc])*
        fn $base<$($gen)*>($($args)*) -> $ret $body

        #[doc = concat!("[`", stringify!($base), "`] compiled for AVX2.")]
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        fn $avx2<$($gen)*>($($args)*) -> $ret $body

        #[doc = concat!("[`", stringify!($base), "`] compiled for AVX-512.")]
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx512f,avx512dq,avx512vl")]
        fn $avx512<$($gen)*>($($args)*) -> $ret $body
    };
}
pub(crate) use per_isa;

/// The instruction set the batched loop runs with on this machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    Avx512,
    Avx2,
    /// Whatever the build's baseline is (SSE2 on x86-64).
    Baseline,
}

impl Isa {
    /// The best one this processor has (runtime detection).
    pub fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512dq")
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

    /// Whether this processor has it.
    pub fn available(self) -> bool {
        match self {
            Isa::Baseline => true,
            Isa::Avx2 => matches!(Isa::detect(), Isa::Avx2 | Isa::Avx512),
            Isa::Avx512 => Isa::detect() == Isa::Avx512,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Isa::Avx512 => "avx512",
            Isa::Avx2 => "avx2",
            Isa::Baseline => "baseline",
        }
    }
}
