//! # seg-net
//!
//! The semantic segmentation of Schwarz et al. (IJRR 2017), after Husain
//! et al. (RA-L 2016): frozen pretrained early layers on RGB and on a
//! depth encoding (HHA, or raw depth for the disaster setup) ([`front`]),
//! three trained layers ([`net`]) trained on cached front features
//! ([`train`]); the per-pixel combination with an object detector's boxes
//! ([`combine`], detections as plain data); pixel-level metrics
//! ([`metrics`], usable without the network).
//!
//! Start from [`SegNetConfig::fast`] (EfficientNet-Lite0, the default),
//! [`SegNetConfig::faithful`] (the published layers) or
//! [`SegNetConfig::disaster`], a [`FrozenFront`] for the frozen part and a
//! [`SegNet`] for the trained part (a model directory), joined in a
//! [`Segmenter`] (optionally averaging each image with its mirror,
//! [`Segmenter::with_flip_test`]). [`data`] reads labelled frames in the APC toolbox layout;
//! [`ClassScores`] holds per-pixel class scores and their informed or
//! uninformed arg-max.
//!
//! ```
//! use rgbd_fusion::ClassMap;
//! use seg_net::combine::{combine, CombineParams, Detection};
//! use seg_net::metrics::PixelEvaluator;
//! use seg_net::ClassScores;
//!
//! // A 6 × 1 strip, background + 2 classes: the segmenter is unsure of
//! // pixels 2–3, a detection of class 1 (0-based) around pixel 3 decides.
//! let bg = vec![0.8, 0.8, 0.3, 0.3, 0.8, 0.8];
//! let c1 = vec![0.1, 0.1, 0.35, 0.35, 0.1, 0.1];
//! let c2 = vec![0.1, 0.1, 0.35, 0.35, 0.1, 0.1];
//! let seg = ClassScores::new(6, 1, 3, [bg, c1, c2].concat())?;
//! let det = Detection { bbox: [2.0, 0.0, 3.0, 0.0], class: 1, score: 0.9, class_probs: vec![] };
//! let labels = combine(&seg, &[det], &CombineParams::default())?.labels(None)?;
//! assert_eq!(labels.as_slice(), &[0, 0, 2, 2, 0, 0]);
//!
//! let truth = ClassMap::new(6, 1, vec![0, 0, 2, 2, 2, 0])?;
//! let mut eval = PixelEvaluator::default();
//! eval.add(&labels, &truth)?;
//! let f1 = eval.finish().per_class[&2].f1;
//! assert!((f1 - 0.8).abs() < 1e-9); // P 1, R 2/3
//! # Ok::<(), seg_net::SegError>(())
//! ```

pub mod combine;
pub mod config;
pub mod data;
pub mod error;
pub mod front;
pub mod metrics;
pub mod model;
pub mod net;
pub mod probs;
pub mod train;

pub use combine::{CombineParams, CombineRule, Detection};
pub use config::{DepthInput, FrontKind, SegNetConfig};
pub use error::SegError;
pub use front::{FrontFeatures, FrozenFront, encode_depth};
pub use model::{SegNet, Segmenter};
pub use probs::ClassScores;
pub use train::{FeatureCache, TrainConfig};

/// The README's examples, compiled and run as doc tests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
