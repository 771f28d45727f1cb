//! File formats: depth and label PNGs and colour images (through the
//! `image` crate: PNG, JPEG, …), the APC 2016 toolbox's
//! `cam.info.txt`, ROS `CameraInfo` YAML, Open3D intrinsic JSON, PFM float maps, and PLY.
//!
//! Every reader returns a typed [`RgbdError`](crate::RgbdError) for
//! malformed input (truncated file, wrong bit depth, short matrix, NaN)
//! and never panics.

mod apc_cam_info;
mod camera_files;
mod image_io;
mod pfm;
mod ply;

pub use apc_cam_info::ApcCamInfo;
pub use camera_files::{
    open3d_intrinsic_json, parse_open3d_intrinsic, parse_ros_camera_info, read_open3d_intrinsic, read_ros_camera_info,
    ros_camera_info_yaml, write_open3d_intrinsic, write_ros_camera_info,
};
pub use image_io::{
    DepthEncoding, GrayImage, MAX_DECODED_IMAGE_BYTES, decode_depth_png, decode_gray8_png, decode_gray16_png,
    decode_rgb, encode_depth_png, encode_gray8_png, encode_gray16_png, encode_rgb_png, read_depth_png, read_gray8_png,
    read_luma, read_rgb, write_depth_png, write_gray8_png, write_rgb_png,
};
pub use pfm::{FloatImage, decode_pfm, read_pfm};
pub use ply::{PlyFormat, write_ply, write_ply_to};
