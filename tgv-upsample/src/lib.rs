//! # tgv-upsample
//!
//! Image-guided anisotropic TGV-L2 depth upsampling and inpainting (Ferstl et al., ICCV 2013) with bicubic, joint-bilateral and colorization baselines.
//!
//! **Not implemented yet**: this crate is a placeholder in the workspace; its
//! API lands with issue 6. See the crate README for the planned scope.
