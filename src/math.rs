//! Numeric aliases: the model is 3D, in SI units (m, kg, s, N, Pa) inside the engine.

/// Floating-point type of the engine.
pub type Real = f64;
/// A 3D vector (position, velocity, force, torque, angular velocity).
pub type Vec3 = nalgebra::Vector3<Real>;

/// Millimetres to metres.
pub const MM: Real = 1e-3;
/// Gigapascals to pascals.
pub const GPA: Real = 1e9;
/// Megapascals to pascals.
pub const MPA: Real = 1e6;
/// Grams per cubic centimetre to kilograms per cubic metre.
pub const G_CM3: Real = 1e3;
/// Kilonewtons to newtons.
pub const KN: Real = 1e3;

/// Series combination of two springs, `a b / (a + b)`.
pub fn series(a: Real, b: Real) -> Real {
    a * b / (a + b)
}

/// Removes the component of `v` along the unit vector `n`.
///
/// Carries a stored shear force or moment into a contact plane that has turned by a small
/// angle θ in one step; the magnitude it loses is of order θ², below the step's own error.
pub fn into_plane(v: Vec3, n: Vec3) -> Vec3 {
    v - n * v.dot(&n)
}

/// Mean and sample standard deviation ((0, 0) when empty, sd 0 for one value).
pub fn mean_sd(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    if x.is_empty() {
        return (0.0, 0.0);
    }
    let m = x.iter().sum::<f64>() / n;
    let sd = if x.len() > 1 {
        (x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    (m, sd)
}

/// Mean and standard error of a sample.
pub fn mean_se(x: &[f64]) -> (f64, f64) {
    let (m, sd) = mean_sd(x);
    (m, sd / (x.len().max(1) as f64).sqrt())
}
