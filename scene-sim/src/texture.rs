//! Procedural textures: every object gets its pattern from its seed. Every
//! instance of a class shares one seed ([`class_texture_seed`]): a product's
//! print is the same on every box of it, as in the APC, so a class is
//! recognisable by its print as well as by its colour, shape and size.
//! Distractors (unknown clutter) get a seed of their own each.

use std::hash::Hasher as _;

use crate::objects::Material;

/// The texture seed of every instance of the class `name`: a fixed,
/// non-zero hash of the name (FNV-1a), the same on every platform and run.
pub fn class_texture_seed(name: &str) -> u64 {
    let mut h = fnv::FnvHasher::default();
    h.write(name.as_bytes());
    h.finish().max(1)
}

fn hash(seed: u64, k: u64) -> f32 {
    let mut z = seed.wrapping_add(k.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
}

/// Surface colour at texture coordinate `uv`: the base colour with a
/// seed-dependent label band, stripes and "print" blocks; white and black
/// materials stay (almost) textureless.
pub fn albedo(base: [f32; 3], material: Material, seed: u64, uv: [f32; 2]) -> [f32; 3] {
    if seed == 0 || matches!(material, Material::White | Material::Black | Material::Transparent) {
        return base;
    }
    let accent = [hash(seed, 1), hash(seed, 2), hash(seed, 3)];
    let (u, v) = (uv[0], uv[1]);
    let band_lo = 0.25 + 0.3 * hash(seed, 4);
    let band = v > band_lo && v < band_lo + 0.25;
    let freq = 3.0 + 12.0 * hash(seed, 5);
    let stripes = ((u * freq).floor() as i32 % 2 == 0) && hash(seed, 6) > 0.5;
    // Blocky "text" inside the band.
    let cell = ((u * 24.0) as u64) * 31 + (v * 40.0) as u64;
    let text = band && hash(seed ^ cell, 7) > 0.55;
    let mix = |a: [f32; 3], b: [f32; 3], t: f32| [0, 1, 2].map(|c| a[c] * (1.0 - t) + b[c] * t);
    let mut c = base;
    if stripes {
        c = mix(c, accent, 0.35);
    }
    if band {
        c = mix(c, [1.0 - base[0], 1.0 - base[1], 1.0 - base[2]], 0.6);
    }
    if text {
        c = mix(c, [0.05, 0.05, 0.05], 0.8);
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn class_seeds_are_fixed_distinct_and_non_zero() {
        // FNV-1a of "a" (the published test vector), and of the empty name (the offset basis).
        assert_eq!(class_texture_seed("a"), 0xAF63_DC4C_8601_EC8C);
        assert_eq!(class_texture_seed(""), 0xCBF2_9CE4_8422_2325);
        let seeds: std::collections::BTreeSet<u64> =
            crate::objects::APC2016_CLASSES.iter().map(|c| class_texture_seed(c.name)).collect();
        assert_eq!(seeds.len(), 39);
        assert!(!seeds.contains(&0));
    }
}
