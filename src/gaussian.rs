//! Standard normal draws from any seeded `rand` generator (Box-Muller, so that only `rand`'s
//! uniform generator is needed and every draw is reproducible from the seed).

use rand::Rng;

/// A standard normal draw (Box-Muller), so that only `rand`'s uniform generator is needed.
pub fn standard_normal<R: Rng>(rng: &mut R) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}
