//! Bundle adjustment for visual odometry, usable on its own.
//!
//! [`bundle_adjust`] minimises the robust reprojection error of camera poses on SE(3) and
//! points in R³ with Levenberg–Marquardt. The normal equations are reduced by the Schur
//! complement on the points (each point's 3x3 block is inverted in closed form) to the
//! reduced camera system, which faer solves with a dense Cholesky factorisation for small
//! windows and a sparse one for large problems; the points are then back-substituted. The
//! sparsity pattern (which cameras share points) is built once per problem.
//!
//! Poses marked fixed stay where they are (gauge and scale of a sliding window), but their
//! observations still constrain the points. [`motion_only`] refines one pose against fixed
//! points.
//!
//! [`optimise_pose_graph`] solves a Sim(3) pose graph (keyframes as similarities, measured
//! relative similarities as edges): the loop closure's correction of a monocular map.

mod ba;
pub mod bal;
mod loss;
pub mod pose_graph;
pub mod synthetic;

pub use ba::{
    bundle_adjust, bundle_adjust_cameras, bundle_adjust_cameras_in, bundle_adjust_in, marginalise,
    motion_only, BaOptions, BaRun, BaSummary, BaWorkspace, BundleProblem, LinearSolver,
    Observation, OptimError, PosePrior,
};
pub use loss::RobustLoss;
pub use pose_graph::{
    optimise_pose_graph, PoseGraphEdge, PoseGraphError, PoseGraphSummary, WorldFromKeyframe,
};
