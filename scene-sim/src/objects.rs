//! The 39 APC 2016 object classes as parameterised shapes.
//!
//! Sizes: bounding-box edges in cm from `apc2016-objects.tsv` of the
//! NimbRo Picking release for APC 2016 (BSD-3), copied here as data. The
//! shape kind, material and base colour of each object are this crate's
//! approximations of the real products.

/// How an object is modelled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShapeKind {
    /// Rectangular box.
    Box,
    /// Upright cylinder (axis along the third edge).
    Cylinder,
    /// Sphere (diameter = first edge).
    Sphere,
    /// Torus (tape roll): outer diameter = first edge, height = third edge.
    Torus,
    /// Thin slab (books, DVDs, mailers).
    Slab,
    /// Soft, bag-like deformed box (plush, socks, gloves).
    Bag,
    /// Brush: a long handle plus a wider head.
    Brush,
}

/// Surface material; drives shading and the depth sensor models.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Material {
    /// Diffuse.
    Matte,
    /// Diffuse with strong specular highlights (plastic wrap, glossy print).
    Glossy,
    /// Metal: specular, mirror-like; structured light often fails on it.
    Metallic,
    /// Clear plastic: little reflection, IR passes through.
    Transparent,
    /// Black, IR-absorbing: active depth sensors see nothing.
    Black,
    /// Textureless white.
    White,
}

/// One APC 2016 object class.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectClass {
    /// Name as in the APC 2016 object list.
    pub name: &'static str,
    /// Bounding-box edges, cm, in the release's order.
    pub size_cm: [f32; 3],
    /// Shape used to model it.
    pub shape: ShapeKind,
    /// Dominant material.
    pub material: Material,
    /// Base colour (sRGB 0–1).
    pub color: [f32; 3],
}

macro_rules! obj {
    ($n:literal, $a:literal, $b:literal, $c:literal, $s:ident, $m:ident, $r:literal, $g:literal, $bl:literal) => {
        ObjectClass {
            name: $n,
            size_cm: [$a, $b, $c],
            shape: ShapeKind::$s,
            material: Material::$m,
            color: [$r, $g, $bl],
        }
    };
}

/// The 39 classes in alphabetical order; class id = index + 1 (0 = background).
pub const APC2016_CLASSES: [ObjectClass; 39] = [
    obj!("barkely_hide_bones", 13.0, 11.0, 4.0, Box, Glossy, 0.85, 0.55, 0.2),
    obj!("cherokee_easy_tee_shirt", 20.0, 20.0, 3.0, Bag, Glossy, 0.2, 0.3, 0.8),
    obj!("clorox_utility_brush", 7.0, 14.0, 9.5, Brush, Matte, 0.1, 0.6, 0.3),
    obj!("cloud_b_plush_bear", 16.0, 10.0, 5.0, Bag, Matte, 0.75, 0.6, 0.45),
    obj!("command_hooks", 17.0, 12.5, 4.5, Box, Glossy, 0.9, 0.9, 0.95),
    obj!("cool_shot_glue_sticks", 15.0, 9.0, 2.0, Box, Glossy, 0.95, 0.75, 0.1),
    obj!("crayola_24_ct", 2.5, 7.0, 10.0, Box, Matte, 0.95, 0.8, 0.1),
    obj!("creativity_chenille_stems", 38.0, 9.5, 2.0, Slab, Matte, 0.9, 0.2, 0.6),
    obj!("dasani_water_bottle", 20.0, 6.0, 6.0, Cylinder, Transparent, 0.7, 0.8, 0.9),
    obj!("dove_beauty_bar", 3.5, 9.0, 6.5, Box, White, 0.95, 0.95, 0.95),
    obj!("dr_browns_bottle_brush", 30.0, 11.0, 5.0, Brush, Matte, 0.3, 0.5, 0.9),
    obj!("easter_turtle_sippy_cup", 9.0, 13.0, 13.0, Cylinder, Glossy, 0.2, 0.8, 0.4),
    obj!("elmers_washable_no_run_school_glue", 3.0, 7.0, 15.0, Box, White, 0.95, 0.9, 0.8),
    obj!("expo_dry_erase_board_eraser", 5.5, 13.0, 4.0, Box, Black, 0.08, 0.08, 0.1),
    obj!("fiskars_scissors_red", 14.0, 6.5, 1.0, Slab, Glossy, 0.85, 0.1, 0.1),
    obj!("fitness_gear_3lb_dumbbell", 7.0, 7.0, 15.0, Cylinder, Glossy, 0.6, 0.2, 0.7),
    obj!("folgers_classic_roast_coffee", 10.0, 10.0, 14.0, Cylinder, Glossy, 0.8, 0.15, 0.1),
    obj!("hanes_tube_socks", 20.0, 18.0, 9.0, Bag, Matte, 0.9, 0.9, 0.85),
    obj!("i_am_a_bunny_book", 20.0, 17.0, 0.5, Slab, Glossy, 0.95, 0.85, 0.5),
    obj!("jane_eyre_dvd", 19.0, 13.5, 1.5, Slab, Glossy, 0.3, 0.2, 0.25),
    obj!("kleenex_paper_towels", 29.0, 12.0, 12.0, Cylinder, Glossy, 0.95, 0.95, 0.9),
    obj!("kleenex_tissue_box", 13.0, 11.5, 11.0, Box, Matte, 0.3, 0.6, 0.9),
    obj!("kyjen_squeakin_eggs_plush_puppies", 12.0, 13.0, 6.5, Bag, Matte, 0.95, 0.7, 0.3),
    obj!("laugh_out_loud_joke_book", 18.0, 11.0, 1.0, Slab, Glossy, 0.2, 0.7, 0.9),
    obj!("oral_b_toothbrush_green", 22.0, 2.5, 2.0, Box, Transparent, 0.3, 0.8, 0.4),
    obj!("oral_b_toothbrush_red", 22.0, 2.5, 2.0, Box, Transparent, 0.8, 0.3, 0.3),
    obj!("peva_shower_curtain_liner", 27.0, 15.0, 3.0, Slab, Glossy, 0.85, 0.85, 0.9),
    obj!("platinum_pets_dog_bowl", 12.0, 12.0, 3.5, Cylinder, Metallic, 0.75, 0.75, 0.8),
    obj!("rawlings_baseball", 7.5, 7.5, 7.5, Sphere, White, 0.95, 0.93, 0.88),
    obj!("rolodex_jumbo_pencil_cup", 11.0, 11.0, 14.0, Cylinder, Black, 0.1, 0.1, 0.1),
    obj!("safety_first_outlet_plugs", 20.0, 9.0, 3.0, Box, Glossy, 0.9, 0.9, 0.9),
    obj!("scotch_bubble_mailer", 28.5, 24.5, 1.0, Slab, Matte, 0.9, 0.8, 0.4),
    obj!("scotch_duct_tape", 9.5, 9.5, 5.0, Torus, Metallic, 0.6, 0.6, 0.62),
    obj!("soft_white_lightbulb", 12.0, 6.5, 6.5, Cylinder, Glossy, 0.95, 0.95, 0.9),
    obj!("staples_index_cards", 13.0, 8.0, 2.0, Box, White, 0.95, 0.95, 0.95),
    obj!("ticonderoga_12_pencils", 21.5, 9.5, 1.0, Slab, Glossy, 0.95, 0.8, 0.1),
    obj!("up_glucose_bottle", 7.0, 7.0, 14.0, Cylinder, Glossy, 0.9, 0.4, 0.2),
    obj!("womens_knit_gloves", 20.0, 12.0, 3.0, Bag, Matte, 0.4, 0.4, 0.45),
    obj!("woods_extension_cord", 17.0, 8.0, 3.0, Bag, Glossy, 0.2, 0.7, 0.3),
];

/// The six object classes of the disaster-response workbench task
/// (class ids 1–6 in that data set), with approximate sizes (cm).
pub const WORKBENCH_CLASSES: [ObjectClass; 6] = [
    obj!("clamp", 15.0, 8.0, 3.0, Brush, Metallic, 0.85, 0.4, 0.1),
    obj!("door_handle", 14.0, 6.0, 3.0, Brush, Metallic, 0.7, 0.7, 0.72),
    obj!("driller", 25.0, 8.0, 22.0, Brush, Glossy, 0.1, 0.45, 0.75),
    obj!("extension_box", 25.0, 6.0, 4.0, Box, White, 0.95, 0.95, 0.92),
    obj!("stapler", 17.0, 4.0, 6.0, Box, Black, 0.12, 0.12, 0.14),
    obj!("wrench", 20.0, 4.0, 1.0, Slab, Metallic, 0.65, 0.65, 0.68),
];

/// Class by name in [`APC2016_CLASSES`]; returns the 1-based class id.
pub fn apc_class_id(name: &str) -> Option<u8> {
    APC2016_CLASSES.iter().position(|c| c.name == name).map(|i| i as u8 + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_alphabetical_and_ids_match_the_apc_list() {
        for w in APC2016_CLASSES.windows(2) {
            assert!(w[0].name < w[1].name, "{} !< {}", w[0].name, w[1].name);
        }
        // Ids used by the shared real scene's labels.
        assert_eq!(apc_class_id("creativity_chenille_stems"), Some(8));
        assert_eq!(apc_class_id("i_am_a_bunny_book"), Some(19));
        assert_eq!(apc_class_id("kleenex_tissue_box"), Some(22));
        assert_eq!(apc_class_id("laugh_out_loud_joke_book"), Some(24));
    }
}
