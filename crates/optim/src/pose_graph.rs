//! A Sim(3) pose graph: keyframe poses as similarities, edges as measured relative
//! similarities, solved by Levenberg–Marquardt on faer's sparse Cholesky factorisation.
//!
//! A monocular map drifts in scale as well as in pose; closing a loop with rigid edges would
//! leave the scale drift in place. With similarities the correction spreads scale too
//! ("Scale Drift-Aware Large Scale Monocular SLAM", Strasdat, Montiel and Davison, RSS 2010).
//!
//! Node `i` is `world_from_i`; an edge `(i, j)` measures `i_from_j`. Its error is the tangent
//! `(log R, t, ln s)` of `measured⁻¹ · world_from_i⁻¹ · world_from_j`, weighted per
//! component; the Jacobians are central differences of it through the nodes' retractions
//! (seven numbers per node, cheap next to the factorisation).

use std::collections::BTreeMap;
use std::ops::Range;

use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, Side};
use monocle_geometry::{Camera, Sim3, Sim3Tangent, World};
use nalgebra::{SMatrix, SVector};

/// A keyframe's pose as a similarity: `world_from_keyframe`.
pub type WorldFromKeyframe = Sim3<World, Camera>;

type Matrix7 = SMatrix<f64, 7, 7>;

/// One measured relative similarity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseGraphEdge {
    /// The node the measurement is expressed in.
    pub from: usize,
    /// The node measured.
    pub to: usize,
    /// `from_from_to`: where `to` is seen from `from`.
    pub measured: Sim3<Camera, Camera>,
    /// Per component of the error `(ω, t, ln s)`, one over its standard deviation.
    pub weight: SVector<f64, 7>,
}

/// What an optimisation did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseGraphSummary {
    /// Weighted squared error before.
    pub initial_cost: f64,
    /// Weighted squared error after.
    pub final_cost: f64,
    /// Iterations run.
    pub iterations: usize,
}

/// Bad pose-graph input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PoseGraphError {
    /// An edge names a node that does not exist, or joins a node to itself.
    #[error("edge {edge} joins nodes {from} and {to} of {nodes}")]
    BadEdge {
        /// The edge's index.
        edge: usize,
        /// Its first node.
        from: usize,
        /// Its second node.
        to: usize,
        /// The number of nodes.
        nodes: usize,
    },
    /// A node, a measurement or a weight that is not finite (or a scale that is not positive).
    #[error("{0} is not finite")]
    NotFinite(String),
    /// The fixed nodes are none, or do not exist.
    #[error("fixed nodes {fixed:?} of {nodes}")]
    BadFixed {
        /// The fixed node.
        fixed: Range<usize>,
        /// The number of nodes.
        nodes: usize,
    },
}

/// The error of one edge, weighted.
fn edge_error(
    edge: &PoseGraphEdge,
    from: &WorldFromKeyframe,
    to: &WorldFromKeyframe,
) -> Sim3Tangent {
    let predicted: Sim3<Camera, Camera> = from.inverse() * *to;
    (edge.measured.inverse() * predicted)
        .tangent()
        .component_mul(&edge.weight)
}

fn cost(nodes: &[WorldFromKeyframe], edges: &[PoseGraphEdge]) -> f64 {
    edges
        .iter()
        .map(|e| edge_error(e, &nodes[e.from], &nodes[e.to]).norm_squared())
        .sum()
}

/// Step of the central differences.
const DIFF_STEP: f64 = 1e-6;

/// The error's Jacobians with respect to the retraction steps of `from` and `to`.
fn jacobians(
    edge: &PoseGraphEdge,
    from: &WorldFromKeyframe,
    to: &WorldFromKeyframe,
) -> (Matrix7, Matrix7) {
    let mut jf = Matrix7::zeros();
    let mut jt = Matrix7::zeros();
    for k in 0..7 {
        let mut step = Sim3Tangent::zeros();
        step[k] = DIFF_STEP;
        let d = |a: Sim3Tangent, b: Sim3Tangent| (a - b) / (2.0 * DIFF_STEP);
        jf.set_column(
            k,
            &d(
                edge_error(edge, &from.retract(&step), to),
                edge_error(edge, &from.retract(&-step), to),
            ),
        );
        jt.set_column(
            k,
            &d(
                edge_error(edge, from, &to.retract(&step)),
                edge_error(edge, from, &to.retract(&-step)),
            ),
        );
    }
    (jf, jt)
}

fn check(
    nodes: &[WorldFromKeyframe],
    edges: &[PoseGraphEdge],
    fixed: &Range<usize>,
) -> Result<(), PoseGraphError> {
    let n = nodes.len();
    if fixed.is_empty() || fixed.end > n {
        return Err(PoseGraphError::BadFixed {
            fixed: fixed.clone(),
            nodes: n,
        });
    }
    if let Some(i) = nodes.iter().position(|s| !s.is_valid()) {
        return Err(PoseGraphError::NotFinite(format!("node {i}")));
    }
    for (k, e) in edges.iter().enumerate() {
        if e.from >= n || e.to >= n || e.from == e.to {
            return Err(PoseGraphError::BadEdge {
                edge: k,
                from: e.from,
                to: e.to,
                nodes: n,
            });
        }
        if !e.measured.is_valid() || !e.weight.iter().all(|w| w.is_finite() && *w >= 0.0) {
            return Err(PoseGraphError::NotFinite(format!("edge {k}")));
        }
    }
    Ok(())
}

/// Optimises `nodes` in place against `edges`, the nodes `fixed` held (at least one: the
/// gauge, position, orientation and scale; more for a map whose poses are given), for at most `max_iterations` Levenberg–Marquardt steps. A step that
/// does not lower the cost is undone and the damping raised; the nodes never get worse.
pub fn optimise_pose_graph(
    nodes: &mut [WorldFromKeyframe],
    edges: &[PoseGraphEdge],
    fixed: Range<usize>,
    max_iterations: usize,
) -> Result<PoseGraphSummary, PoseGraphError> {
    check(nodes, edges, &fixed)?;
    let initial_cost = cost(nodes, edges);
    let mut summary = PoseGraphSummary {
        initial_cost,
        final_cost: initial_cost,
        iterations: 0,
    };
    // Free nodes are numbered in order, skipping the fixed ones.
    let held = fixed.len();
    let free = |i: usize| (!fixed.contains(&i)).then(|| if i < fixed.start { i } else { i - held });
    let free_nodes = nodes.len() - held;
    let unknowns = 7 * free_nodes;
    if unknowns == 0 || edges.is_empty() {
        return Ok(summary);
    }
    let mut lambda = 1e-4;
    let mut current = initial_cost;
    for _ in 0..max_iterations {
        summary.iterations += 1;
        // Normal equations, block by block (upper triangle by free index).
        let mut blocks: BTreeMap<(usize, usize), Matrix7> = BTreeMap::new();
        let mut gradient = vec![Sim3Tangent::zeros(); free_nodes];
        for e in edges {
            let (a, b) = (&nodes[e.from], &nodes[e.to]);
            let r = edge_error(e, a, b);
            let (ja, jb) = jacobians(e, a, b);
            let parts = [(free(e.from), ja), (free(e.to), jb)];
            for &(p, jp) in &parts {
                let Some(p) = p else { continue };
                gradient[p] += jp.transpose() * r;
                for &(q, jq) in &parts {
                    let Some(q) = q else { continue };
                    if p <= q {
                        *blocks.entry((p, q)).or_insert_with(Matrix7::zeros) += jp.transpose() * jq;
                    }
                }
            }
        }
        // Every free node needs a diagonal block, even one no edge reaches.
        for p in 0..free_nodes {
            blocks.entry((p, p)).or_insert_with(Matrix7::zeros);
        }
        let step = loop {
            let mut triplets = Vec::with_capacity(blocks.len() * 98);
            for (&(p, q), block) in &blocks {
                for r in 0..7 {
                    for c in 0..7 {
                        let mut v = block[(r, c)];
                        if p == q && r == c {
                            // Marquardt's damping, floored for nodes with no constraint.
                            v += lambda * v.max(1e-9);
                        }
                        triplets.push(Triplet::new(7 * p + r, 7 * q + c, v));
                        if p != q {
                            triplets.push(Triplet::new(7 * q + c, 7 * p + r, v));
                        }
                    }
                }
            }
            let mut rhs = Mat::<f64>::zeros(unknowns, 1);
            for (p, g) in gradient.iter().enumerate() {
                for k in 0..7 {
                    rhs[(7 * p + k, 0)] = -g[k];
                }
            }
            let solved =
                SparseColMat::<usize, f64>::try_new_from_triplets(unknowns, unknowns, &triplets)
                    .ok()
                    .and_then(|m| m.as_ref().sp_cholesky(Side::Lower).ok())
                    .map(|llt| llt.solve(&rhs));
            let Some(x) = solved else {
                lambda *= 10.0;
                if lambda > 1e8 {
                    break None;
                }
                continue;
            };
            let mut trial = nodes.to_vec();
            for (i, node) in trial.iter_mut().enumerate() {
                if let Some(p) = free(i) {
                    let d = Sim3Tangent::from_fn(|k, _| x[(7 * p + k, 0)]);
                    *node = node.retract(&d);
                }
            }
            let trial_cost = if trial.iter().all(|s| s.is_valid()) {
                cost(&trial, edges)
            } else {
                f64::INFINITY
            };
            if trial_cost < current {
                lambda = (lambda / 10.0).max(1e-9);
                break Some((trial, trial_cost));
            }
            lambda *= 10.0;
            if lambda > 1e8 {
                break None;
            }
        };
        let Some((trial, trial_cost)) = step else {
            break;
        };
        let improvement = current - trial_cost;
        nodes.copy_from_slice(&trial);
        current = trial_cost;
        if improvement <= 1e-10 * current.max(1e-300) {
            break;
        }
    }
    summary.final_cost = current;
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, Vector3};

    fn node(yaw: f64, x: f64, z: f64, scale: f64) -> WorldFromKeyframe {
        Sim3::new(
            scale,
            Rotation3::from_axis_angle(&Vector3::y_axis(), yaw),
            Vector3::new(x, 0.0, z),
        )
    }

    fn edge(from: usize, to: usize, nodes: &[WorldFromKeyframe]) -> PoseGraphEdge {
        PoseGraphEdge {
            from,
            to,
            measured: nodes[from].inverse() * nodes[to],
            weight: SVector::<f64, 7>::repeat(1.0),
        }
    }

    /// A square driven once with scale and heading drift: a loop edge measured from the truth
    /// pulls the last node back onto the first, and spreads the drift along the chain.
    #[test]
    fn a_loop_edge_removes_the_drift_of_a_chain() {
        let n = 40;
        let truth: Vec<_> = (0..n)
            .map(|i| {
                let a = i as f64 / n as f64 * std::f64::consts::TAU;
                node(a, 10.0 * a.sin(), 10.0 * (1.0 - a.cos()), 1.0)
            })
            .collect();
        // Odometry with drift: each step 1 % longer and turned 0.5° more than the truth.
        let mut drifted = vec![truth[0]];
        let step_error = Sim3::<Camera, Camera>::new(
            1.01,
            Rotation3::from_axis_angle(&Vector3::y_axis(), 0.5f64.to_radians()),
            Vector3::zeros(),
        );
        let mut odometry = Vec::new();
        for i in 1..n {
            let measured = step_error * (truth[i - 1].inverse() * truth[i]);
            odometry.push(PoseGraphEdge {
                measured,
                ..edge(i - 1, i, &truth)
            });
            drifted.push(*drifted.last().unwrap() * measured);
        }
        let closing = edge(n - 1, 0, &truth);
        let mut edges = odometry.clone();
        edges.push(closing);
        let error = |nodes: &[WorldFromKeyframe]| {
            nodes
                .iter()
                .zip(&truth)
                .map(|(a, b)| (a.translation - b.translation).norm())
                .fold(0.0, f64::max)
        };
        let before = error(&drifted);
        let mut nodes = drifted.clone();
        let summary = optimise_pose_graph(&mut nodes, &edges, 0..1, 20).unwrap();
        let after = error(&nodes);
        assert!(
            summary.final_cost < 0.01 * summary.initial_cost,
            "{summary:?}"
        );
        assert!(after < 0.2 * before, "{before} → {after}");
        assert_eq!(nodes[0], drifted[0]);
        // Without the loop edge nothing moves: the odometry alone is already satisfied.
        let mut alone = drifted.clone();
        optimise_pose_graph(&mut alone, &odometry, 0..1, 20).unwrap();
        assert!(error(&alone) > 0.99 * before);
        // The same input gives the same bytes.
        let mut again = drifted.clone();
        optimise_pose_graph(&mut again, &edges, 0..1, 20).unwrap();
        assert_eq!(again, nodes);
    }

    #[test]
    fn bad_graphs_are_errors() {
        let nodes = vec![node(0.0, 0.0, 0.0, 1.0), node(0.1, 1.0, 0.0, 1.0)];
        let mut n = nodes.clone();
        let e = edge(0, 1, &nodes);
        let bad = PoseGraphEdge { to: 2, ..e };
        assert!(matches!(
            optimise_pose_graph(&mut n, &[bad], 0..1, 5),
            Err(PoseGraphError::BadEdge { .. })
        ));
        let self_loop = PoseGraphEdge { to: 0, ..e };
        assert!(optimise_pose_graph(&mut n, &[self_loop], 0..1, 5).is_err());
        assert!(matches!(
            optimise_pose_graph(&mut n, &[e], 2..3, 5),
            Err(PoseGraphError::BadFixed { .. })
        ));
        let mut nan = nodes.clone();
        nan[1].translation.x = f64::NAN;
        assert!(optimise_pose_graph(&mut nan, &[e], 0..1, 5).is_err());
        // A consistent graph is left as it is.
        let summary = optimise_pose_graph(&mut n, &[e], 0..1, 5).unwrap();
        assert!(summary.final_cost < 1e-20);
    }
}
