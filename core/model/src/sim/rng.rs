//! A small deterministic random number generator: xoshiro256** (Blackman & Vigna) seeded
//! through SplitMix64, with Box–Muller gaussians.
//!
//! Written here rather than taken from a crate so that the simulator's output is fixed by
//! this file alone: the same seed gives the same samples bit for bit on every build, and no
//! dependency update can change a recorded run. Not for cryptography.

/// SplitMix64 step: turns any seed (even 0) into well-mixed state words.
fn splitmix64(x: &mut u64) -> u64 {
    *x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *x;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// xoshiro256** with a cached second Box–Muller gaussian. Plain data: copying it forks the
/// stream.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rng {
    s: [u64; 4],
    spare: Option<f64>,
}

impl Rng {
    /// A generator from a 64-bit seed.
    pub fn new(seed: u64) -> Self {
        let mut x = seed;
        let s = [
            splitmix64(&mut x),
            splitmix64(&mut x),
            splitmix64(&mut x),
            splitmix64(&mut x),
        ];
        Self { s, spare: None }
    }

    /// An independent stream for one component (`stream` = a fixed component number), so
    /// adding draws to one component never shifts another's sequence.
    pub fn stream(seed: u64, stream: u64) -> Self {
        let mut x = seed ^ stream.wrapping_mul(0xD1B5_4A32_D192_ED03);
        let _ = splitmix64(&mut x);
        Self::new(x)
    }

    /// A generator with the raw state words (for checking against the reference output).
    pub fn from_state(s: [u64; 4]) -> Self {
        Self { s, spare: None }
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let out = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        out
    }

    /// Uniform in `[0, 1)` with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal by Box–Muller; every second call returns the cached partner.
    pub fn gaussian(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        // 1 - u lies in (0, 1], so the logarithm is finite.
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }

    /// Three independent standard normals.
    pub fn gaussian3(&mut self) -> crate::Vector3 {
        let x = self.gaussian();
        let y = self.gaussian();
        let z = self.gaussian();
        crate::Vector3::new(x, y, z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_reference_xoshiro256starstar() {
        // Reference sequence of xoshiro256** from state [1, 2, 3, 4] (as in rand_xoshiro's
        // tests, which follow the authors' C code).
        let mut r = Rng::from_state([1, 2, 3, 4]);
        let want: [u64; 10] = [
            11520,
            0,
            1509978240,
            1215971899390074240,
            1216172134540287360,
            607988272756665600,
            16172922978634559625,
            8476171486693032832,
            10595114339597558777,
            2904607092377533576,
        ];
        for w in want {
            assert_eq!(r.next_u64(), w);
        }
    }

    #[test]
    fn seeds_and_streams_are_deterministic_and_distinct() {
        let (mut a, mut b, mut c) = (Rng::new(7), Rng::new(7), Rng::new(8));
        let va: Vec<u64> = (0..8).map(|_| a.next_u64()).collect();
        let vb: Vec<u64> = (0..8).map(|_| b.next_u64()).collect();
        let vc: Vec<u64> = (0..8).map(|_| c.next_u64()).collect();
        assert_eq!(va, vb);
        assert_ne!(va, vc);
        assert_ne!(Rng::stream(7, 1).next_u64(), Rng::stream(7, 2).next_u64());
        // Seed 0 is fine (SplitMix64 mixes it).
        assert_ne!(Rng::new(0).next_u64(), 0);
    }

    #[test]
    fn uniform_and_gaussian_moments() {
        let mut r = Rng::new(42);
        let n = 200_000;
        let (mut su, mut sg, mut sg2, mut sg4) = (0.0, 0.0, 0.0, 0.0);
        for _ in 0..n {
            let u = r.uniform();
            assert!((0.0..1.0).contains(&u));
            su += u;
            let g = r.gaussian();
            assert!(g.is_finite());
            sg += g;
            sg2 += g * g;
            sg4 += g * g * g * g;
        }
        let nf = n as f64;
        assert!((su / nf - 0.5).abs() < 0.005);
        assert!((sg / nf).abs() < 0.01);
        assert!((sg2 / nf - 1.0).abs() < 0.02);
        assert!((sg4 / nf - 3.0).abs() < 0.1, "kurtosis of a normal is 3");
    }
}
