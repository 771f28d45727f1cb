//! # densecap-net
//!
//! The object detector of Schwarz et al. (IJRR 2017), after DenseCap
//! (Johnson et al., CVPR 2016): a frozen pretrained backbone to stride 16
//! ([`features`]; optionally its last blocks fine-tuned,
//! [`DenseCapConfig::tuned_blocks`]; its stride-8 level joined in with
//! [`DenseCapConfig::feature_stride`]), a region proposal network and a recognition head
//! ([`net`]) joined by differentiable bilinear RoI sampling ([`roi`]),
//! trained on cached backbone features ([`train`]), with the paper's
//! detection metrics ([`metrics`], usable without the network).
//!
//! Start from [`DenseCapConfig::fast`] (EfficientNet-Lite0) or
//! [`DenseCapConfig::paper`] (VGG-16), a [`FeatureExtractor`] for the
//! backbone and a [`DenseCap`] for the trained part
//! ([`DenseCap::from_pretrained`] builds one for any config, fine-tuned
//! blocks included). Around them:
//! [`data`] reads labelled frames in the APC toolbox layout, [`eval`]
//! caches training features and scores test frames, [`svm`] holds the
//! plain and tailored Platt-scaled SVMs, [`distill`] trains an HHA
//! backbone by cross-modal distillation, [`coco`] reads and writes COCO
//! JSON, [`anchors`] and [`boxes`] the geometry, [`schedule`] the paper's
//! learning-rate schedule, [`views`] the final NMS over one view of an
//! image or over the image and its mirror (test-time flip,
//! [`InferenceParams::flip_test`]).
//!
//! ```
//! use std::collections::BTreeSet;
//! use densecap_net::boxes::{nms, BoxXyxy};
//! use densecap_net::metrics::{mean_average_precision, ApReading, Detection, GroundTruth};
//!
//! // Two overlapping detections of one object: NMS keeps the better one.
//! let boxes = [BoxXyxy::new(10.0, 10.0, 50.0, 60.0), BoxXyxy::new(12.0, 10.0, 52.0, 60.0)];
//! assert_eq!(nms(&boxes, &[0.9, 0.8], 0.7, 100), vec![0]);
//!
//! // Score it: one object, found → AP 1.
//! let gt = [GroundTruth::new(0, 3, boxes[0])];
//! let det = [Detection { image_id: 0, class: 3, score: 0.9, bbox: boxes[1], class_probs: vec![] }];
//! let map = mean_average_precision(&det, &gt, 4, ApReading::Paper);
//! assert_eq!(map.map, 1.0);
//! ```

pub mod anchors;
pub mod boxes;
pub mod coco;
pub mod config;
pub mod data;
pub mod detector;
pub mod distill;
pub mod error;
pub mod eval;
pub mod features;
pub mod metrics;
pub mod net;
pub mod roi;
pub mod schedule;
pub mod svm;
pub mod train;
pub mod views;

pub use boxes::BoxXyxy;
pub use config::{BackboneKind, DenseCapConfig, DepthOptions, InferenceParams};
pub use detector::DenseCap;
pub use error::DetectError;
pub use features::{FeatureExtractor, Features};
pub use metrics::{Detection, GroundTruth};
pub use train::{FeatureCache, TrainConfig};
pub use views::ScoredView;

/// The README's examples, compiled and run as doc tests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
