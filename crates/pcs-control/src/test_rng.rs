//! The seeded generator of the tests: the crate's unit tests (`#[cfg(test)]`) and its
//! integration tests (which take this file by its path) draw their arbitrary inputs from it.

/// Uniform values in [0, 1) from `seed` (≠ 0): xorshift64 (shifts 13, 7, 17), the top 53 bits.
pub fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    }
}
