//! # cnn-backbones
//!
//! Pretrained CNN feature extractors (EfficientNet-Lite0, VGG-16, OverFeat front end) on burn, with PyTorch/safetensors weight loading.
//!
//! **Not implemented yet**: this crate is a placeholder in the workspace; its
//! API lands with issue 9. See the crate README for the planned scope.
