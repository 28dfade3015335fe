//! The number types the contact kernels are written over: `f64` (one contact) and [`FL`]
//! ([`LANES`] contacts side by side in SIMD lanes), with a 3-vector [`V3`] of either.
//!
//! Why: a contact is a dependent chain of square roots and divisions, so one contact at a
//! time waits on latency; independent contacts in lanes share each instruction. The laws
//! and the contact geometry are written once, generic over [`Lane`]. Every lane op is the
//! scalar IEEE op (add, mul, div, sqrt; no FMA), and branches are selects, so a contact
//! gives the same bits in a lane as alone (tested in `dem/kernel.rs`).

use super::state::Vec3;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// Contacts per SIMD block.
pub const LANES: usize = 8;

/// A number over one or more contacts.
pub trait Lane:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// Per-lane outcome of a comparison.
    type Mask: Copy;
    fn splat(x: f64) -> Self;
    fn sqrt(self) -> Self;
    /// `f64::max` per lane.
    fn max(self, o: Self) -> Self;
    fn gt(self, o: Self) -> Self::Mask;
    fn lt(self, o: Self) -> Self::Mask;
    /// `a` where the mask is set, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
}

impl Lane for f64 {
    type Mask = bool;
    #[inline(always)]
    fn splat(x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn max(self, o: f64) -> f64 {
        f64::max(self, o)
    }
    #[inline(always)]
    fn gt(self, o: f64) -> bool {
        self > o
    }
    #[inline(always)]
    fn lt(self, o: f64) -> bool {
        self < o
    }
    #[inline(always)]
    fn select(m: bool, a: f64, b: f64) -> f64 {
        if m {
            a
        } else {
            b
        }
    }
}

/// [`LANES`] `f64` lanes, one contact each.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FL(pub [f64; LANES]);

impl FL {
    #[inline(always)]
    fn map(f: impl Fn(usize) -> f64) -> FL {
        FL(std::array::from_fn(f))
    }
}

macro_rules! fl_binop {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for FL {
            type Output = FL;
            #[inline(always)]
            fn $f(self, o: FL) -> FL {
                FL::map(|l| self.0[l] $op o.0[l])
            }
        }
    };
}
fl_binop!(Add, add, +);
fl_binop!(Sub, sub, -);
fl_binop!(Mul, mul, *);
fl_binop!(Div, div, /);

impl Neg for FL {
    type Output = FL;
    #[inline(always)]
    fn neg(self) -> FL {
        FL::map(|l| -self.0[l])
    }
}

impl Lane for FL {
    /// All ones where set: a select is a bitwise blend, so both sides are computed in
    /// every lane and nothing is left to per-lane branches (which the compiler otherwise
    /// makes of a division or root used on one side only).
    type Mask = [u64; LANES];
    #[inline(always)]
    fn splat(x: f64) -> FL {
        FL([x; LANES])
    }
    #[inline(always)]
    fn sqrt(self) -> FL {
        FL::map(|l| self.0[l].sqrt())
    }
    #[inline(always)]
    fn max(self, o: FL) -> FL {
        FL::map(|l| self.0[l].max(o.0[l]))
    }
    #[inline(always)]
    fn gt(self, o: FL) -> [u64; LANES] {
        std::array::from_fn(|l| 0u64.wrapping_sub((self.0[l] > o.0[l]) as u64))
    }
    #[inline(always)]
    fn lt(self, o: FL) -> [u64; LANES] {
        std::array::from_fn(|l| 0u64.wrapping_sub((self.0[l] < o.0[l]) as u64))
    }
    #[inline(always)]
    fn select(m: [u64; LANES], a: FL, b: FL) -> FL {
        FL::map(|l| f64::from_bits((a.0[l].to_bits() & m[l]) | (b.0[l].to_bits() & !m[l])))
    }
}

/// A 3-vector over lanes; its ops are nalgebra's, in nalgebra's order of operations.
#[derive(Clone, Copy, Debug, Default)]
pub struct V3<L> {
    pub x: L,
    pub y: L,
    pub z: L,
}

impl<L: Lane> V3<L> {
    #[inline(always)]
    pub fn scale(&self, s: L) -> V3<L> {
        V3 {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }
    /// (x x' + y y') + z z', as nalgebra's `dot` and `norm_squared`.
    #[inline(always)]
    pub fn dot(&self, b: &V3<L>) -> L {
        self.x * b.x + self.y * b.y + self.z * b.z
    }
    #[inline(always)]
    pub fn cross(&self, b: &V3<L>) -> V3<L> {
        V3 {
            x: self.y * b.z - self.z * b.y,
            y: self.z * b.x - self.x * b.z,
            z: self.x * b.y - self.y * b.x,
        }
    }
    #[inline(always)]
    pub fn select(m: L::Mask, a: &V3<L>, b: &V3<L>) -> V3<L> {
        V3 {
            x: L::select(m, a.x, b.x),
            y: L::select(m, a.y, b.y),
            z: L::select(m, a.z, b.z),
        }
    }
}

impl<L: Lane> Add for V3<L> {
    type Output = V3<L>;
    #[inline(always)]
    fn add(self, b: V3<L>) -> V3<L> {
        V3 {
            x: self.x + b.x,
            y: self.y + b.y,
            z: self.z + b.z,
        }
    }
}

impl<L: Lane> Sub for V3<L> {
    type Output = V3<L>;
    #[inline(always)]
    fn sub(self, b: V3<L>) -> V3<L> {
        V3 {
            x: self.x - b.x,
            y: self.y - b.y,
            z: self.z - b.z,
        }
    }
}

impl<L: Lane> Neg for V3<L> {
    type Output = V3<L>;
    #[inline(always)]
    fn neg(self) -> V3<L> {
        V3 {
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }
}

impl From<Vec3> for V3<f64> {
    #[inline(always)]
    fn from(v: Vec3) -> V3<f64> {
        V3 {
            x: v.x,
            y: v.y,
            z: v.z,
        }
    }
}

impl From<V3<f64>> for Vec3 {
    #[inline(always)]
    fn from(v: V3<f64>) -> Vec3 {
        Vec3::new(v.x, v.y, v.z)
    }
}

impl V3<FL> {
    /// Lane l := `f(l)`.
    #[inline(always)]
    pub fn from_lanes(f: impl Fn(usize) -> Vec3) -> V3<FL> {
        let mut v = V3::<FL>::default();
        for l in 0..LANES {
            let a = f(l);
            v.x.0[l] = a.x;
            v.y.0[l] = a.y;
            v.z.0[l] = a.z;
        }
        v
    }
    /// Lane `l`.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> Vec3 {
        Vec3::new(self.x.0[l], self.y.0[l], self.z.0[l])
    }
}

/// Whether the CPU has the AVX-512 subset the lane passes use (F, VL, DQ), checked once.
#[cfg(target_arch = "x86_64")]
#[inline]
pub(crate) fn has_avx512() -> bool {
    use std::sync::OnceLock;
    static HAS: OnceLock<bool> = OnceLock::new();
    *HAS.get_or_init(|| {
        std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512vl")
            && std::arch::is_x86_feature_detected!("avx512dq")
    })
}

/// `$vis fn $name(args) -> R` that runs `$inner(args)` (first form) or its own body
/// (second form: the function written once, inside the macro) compiled with AVX-512 (F,
/// VL, DQ) or else AVX2 when the CPU has it (runtime check), and as plain code otherwise:
/// the same source, so the same results (no FMA is enabled; lanes are independent IEEE
/// ops). Used for the lane passes and the flat loops. With AVX-512 a block of
/// [`LANES`] = 8 contacts is one zmm register per value, and the 32 registers hold two
/// blocks' worth of the kernel's dependent chains of roots and divisions: 1.065x
/// particle-steps/s against AVX2 at 4 lanes (`bench/ab/run.sh`, 3 rounds, 125 balls);
/// on an AVX2-only CPU 8 lanes are two ymm each (0.98x against 4 lanes there).
macro_rules! simd_dispatch {
    ($(#[$m:meta])* $vis:vis fn $name:ident $(<$($g:ident: $b:path),*>)? ($($a:ident: $t:ty),* $(,)?) $(-> $r:ty)? $body:block) => {
        $(#[$m])*
        $vis fn $name $(<$($g: $b),*>)? ($($a: $t),*) $(-> $r)? {
            #[inline(always)]
            fn body $(<$($g: $b),*>)? ($($a: $t),*) $(-> $r)? $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2,avx512f,avx512vl,avx512dq")]
                unsafe fn avx512 $(<$($g: $b),*>)? ($($a: $t),*) $(-> $r)? {
                    body $(::<$($g),*>)? ($($a),*)
                }
                #[target_feature(enable = "avx2")]
                unsafe fn avx2 $(<$($g: $b),*>)? ($($a: $t),*) $(-> $r)? {
                    body $(::<$($g),*>)? ($($a),*)
                }
                if $crate::dem::lane::has_avx512() {
                    // SAFETY: the CPU supports AVX-512 F, VL and DQ (checked just above).
                    return unsafe { avx512 $(::<$($g),*>)? ($($a),*) };
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2 (checked just above).
                    return unsafe { avx2 $(::<$($g),*>)? ($($a),*) };
                }
            }
            body $(::<$($g),*>)? ($($a),*)
        }
    };
}
pub(crate) use simd_dispatch;
