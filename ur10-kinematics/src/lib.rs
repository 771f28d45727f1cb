//! # ur10-kinematics
//!
//! UR10 arm with a linear + rotary suction end effector: FK, analytic and nullspace IK, keyframe motions, collision checks.
//!
//! **Not implemented yet**: this crate is a placeholder in the workspace; its
//! API lands with issue 7. See the crate README for the planned scope.
