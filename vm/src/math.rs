//! Lane math kernels (placeholder implementation; see the `math` helper's work).
#![allow(missing_docs)]

macro_rules! unary {
    ($($name:ident, $lanes:ident, $f:expr;)*) => {$(
        #[inline]
        pub fn $name(x: f32) -> f32 { ($f)(x) }
        #[inline(always)]
        pub fn $lanes(x: &[f32], out: &mut [f32]) {
            let out = &mut out[..x.len()];
            for i in 0..x.len() { out[i] = $name(x[i]); }
        }
    )*};
}
macro_rules! binary {
    ($($name:ident, $lanes:ident, $f:expr;)*) => {$(
        #[inline]
        pub fn $name(a: f32, b: f32) -> f32 { ($f)(a, b) }
        #[inline(always)]
        pub fn $lanes(a: &[f32], b: &[f32], out: &mut [f32]) {
            let out = &mut out[..a.len()];
            let b = &b[..a.len()];
            for i in 0..a.len() { out[i] = $name(a[i], b[i]); }
        }
    )*};
}
unary! {
    floor, floor_lanes, |x: f32| x.floor();
    ceil, ceil_lanes, |x: f32| x.ceil();
    fract, fract_lanes, |x: f32| x - x.floor();
    sin, sin_lanes, |x: f32| x.sin();
    cos, cos_lanes, |x: f32| x.cos();
    tan, tan_lanes, |x: f32| x.tan();
    asin, asin_lanes, |x: f32| x.asin();
    acos, acos_lanes, |x: f32| x.acos();
    atan, atan_lanes, |x: f32| x.atan();
    exp, exp_lanes, |x: f32| x.exp();
    log, log_lanes, |x: f32| x.ln();
    fast_sin, fast_sin_lanes, |x: f32| x.sin();
    fast_cos, fast_cos_lanes, |x: f32| x.cos();
    fast_exp, fast_exp_lanes, |x: f32| x.exp();
    fast_log, fast_log_lanes, |x: f32| x.ln();
}
binary! {
    pow, pow_lanes, |a: f32, b: f32| a.powf(b);
    fast_pow, fast_pow_lanes, |a: f32, b: f32| a.powf(b);
    atan2, atan2_lanes, |a: f32, b: f32| a.atan2(b);
    modulo, modulo_lanes, |a: f32, b: f32| a - b * (a / b).floor();
}
