//! Rigid-body dynamics of a kinematic tree by spatial algebra (Featherstone 2008): the
//! recursive Newton–Euler algorithm (inverse dynamics, hence the bias C(q,q̇)q̇ + g(q)) and the
//! composite-rigid-body algorithm (the joint-space inertia A(q)).
//!
//! Spatial vectors are [angular ; linear], 6 × 1; a motion transform from a parent frame to a
//! child frame is X = [Eᵀ 0 ; −Eᵀ[p]× Eᵀ], E the child's orientation and p its origin in the
//! parent; forces go back with Xᵀ. This first version covers the fixed-base arm
//! ([`Tree::arm`]); the whole robot (platform, wheels, arm) is a tree of the same kind.

use nalgebra::{DMatrix, Isometry3, Matrix3, Matrix6, Vector3, Vector6};

use crate::model::{Body, JointKind, Wmm};

/// How a tree node moves relative to its parent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TreeJoint {
    /// About `axis` (unit, node frame), by a coordinate of q.
    Revolute { axis: Vector3<f64> },
    /// Along `axis`.
    Prismatic { axis: Vector3<f64> },
}

/// One body of the tree and the joint that carries it.
#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    /// Index of the parent node, `None` for a child of the fixed base.
    pub parent: Option<usize>,
    /// The node's frame in its parent's at zero joint value.
    pub placement: Isometry3<f64>,
    pub joint: TreeJoint,
    /// The body, in the node's frame.
    pub body: Body,
}

/// A kinematic tree with one coordinate per node, nodes ordered parents first.
#[derive(Debug, Clone, PartialEq)]
pub struct Tree {
    pub nodes: Vec<Node>,
    /// Gravity in the base frame, m/s².
    pub gravity: Vector3<f64>,
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The spatial inertia of a body about its frame's origin.
pub fn spatial_inertia(b: &Body) -> Matrix6<f64> {
    let c = skew(&b.com);
    let mut i = Matrix6::zeros();
    i.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(b.inertia + c * c.transpose() * b.mass));
    i.fixed_view_mut::<3, 3>(0, 3).copy_from(&(c * b.mass));
    i.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&(c.transpose() * b.mass));
    i.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(Matrix3::identity() * b.mass));
    i
}

/// The motion transform from the parent's frame to a child frame located at `t` in it.
fn motion_transform(t: &Isometry3<f64>) -> Matrix6<f64> {
    let et = t.rotation.to_rotation_matrix().into_inner().transpose();
    let p = skew(&t.translation.vector);
    let mut x = Matrix6::zeros();
    x.fixed_view_mut::<3, 3>(0, 0).copy_from(&et);
    x.fixed_view_mut::<3, 3>(3, 3).copy_from(&et);
    x.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-et * p));
    x
}

/// Spatial motion cross product v × m.
fn cross_motion(v: &Vector6<f64>, m: &Vector6<f64>) -> Vector6<f64> {
    let (w, vl) = (v.fixed_rows::<3>(0), v.fixed_rows::<3>(3));
    let (mw, ml) = (m.fixed_rows::<3>(0), m.fixed_rows::<3>(3));
    let a = w.cross(&mw);
    let b = w.cross(&ml) + vl.cross(&mw);
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

/// Spatial force cross product v ×* f.
fn cross_force(v: &Vector6<f64>, f: &Vector6<f64>) -> Vector6<f64> {
    let (w, vl) = (v.fixed_rows::<3>(0), v.fixed_rows::<3>(3));
    let (n, fl) = (f.fixed_rows::<3>(0), f.fixed_rows::<3>(3));
    let a = w.cross(&n) + vl.cross(&fl);
    let b = w.cross(&fl);
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

impl TreeJoint {
    /// The motion subspace S (6 × 1) in the node frame.
    fn subspace(&self) -> Vector6<f64> {
        match *self {
            TreeJoint::Revolute { axis } => Vector6::new(axis.x, axis.y, axis.z, 0.0, 0.0, 0.0),
            TreeJoint::Prismatic { axis } => Vector6::new(0.0, 0.0, 0.0, axis.x, axis.y, axis.z),
        }
    }

    /// The joint's own motion at value `q`.
    fn motion(&self, q: f64) -> Isometry3<f64> {
        match *self {
            TreeJoint::Revolute { axis } => Isometry3::rotation(axis * q),
            TreeJoint::Prismatic { axis } => {
                Isometry3::translation(axis.x * q, axis.y * q, axis.z * q)
            }
        }
    }
}

impl Tree {
    /// The fixed-base arm of a robot: its base at the mount, the platform held still, gravity
    /// along −z of the platform frame.
    pub fn arm(model: &Wmm) -> Tree {
        let nodes = model
            .arm
            .joints
            .iter()
            .enumerate()
            .map(|(k, j)| Node {
                parent: k.checked_sub(1),
                placement: if k == 0 {
                    model.arm.mount * j.placement
                } else {
                    j.placement
                },
                joint: match j.kind {
                    JointKind::Revolute => TreeJoint::Revolute {
                        axis: j.axis.into_inner(),
                    },
                    JointKind::Prismatic => TreeJoint::Prismatic {
                        axis: j.axis.into_inner(),
                    },
                },
                body: j.link.clone(),
            })
            .collect();
        Tree {
            nodes,
            gravity: Vector3::new(0.0, 0.0, -9.81),
        }
    }

    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    fn transforms(&self, q: &[f64]) -> Vec<Matrix6<f64>> {
        self.nodes
            .iter()
            .zip(q)
            .map(|(n, &qi)| motion_transform(&(n.placement * n.joint.motion(qi))))
            .collect()
    }

    /// Inverse dynamics by RNEA: τ = A(q) q̈ + C(q,q̇) q̇ + g(q).
    pub fn rnea(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> Vec<f64> {
        let n = self.len();
        let x = self.transforms(q);
        // Gravity as an upward acceleration of the base.
        let g = -self.gravity;
        let a0 = Vector6::new(0.0, 0.0, 0.0, g.x, g.y, g.z);
        let mut v = vec![Vector6::zeros(); n];
        let mut a = vec![Vector6::zeros(); n];
        let mut f = vec![Vector6::zeros(); n];
        for i in 0..n {
            let s = self.nodes[i].joint.subspace();
            let (vp, ap) = match self.nodes[i].parent {
                Some(p) => (v[p], a[p]),
                None => (Vector6::zeros(), a0),
            };
            v[i] = x[i] * vp + s * qd[i];
            a[i] = x[i] * ap + s * qdd[i] + cross_motion(&v[i], &(s * qd[i]));
            let inertia = spatial_inertia(&self.nodes[i].body);
            f[i] = inertia * a[i] + cross_force(&v[i], &(inertia * v[i]));
        }
        let mut tau = vec![0.0; n];
        for i in (0..n).rev() {
            tau[i] = self.nodes[i].joint.subspace().dot(&f[i]);
            if let Some(p) = self.nodes[i].parent {
                let back = x[i].transpose() * f[i];
                f[p] += back;
            }
        }
        tau
    }

    /// The joint-space inertia A(q) by CRBA.
    pub fn crba(&self, q: &[f64]) -> DMatrix<f64> {
        let n = self.len();
        let x = self.transforms(q);
        let mut ic: Vec<Matrix6<f64>> = self
            .nodes
            .iter()
            .map(|nd| spatial_inertia(&nd.body))
            .collect();
        for i in (0..n).rev() {
            if let Some(p) = self.nodes[i].parent {
                let up = x[i].transpose() * ic[i] * x[i];
                ic[p] += up;
            }
        }
        let mut a = DMatrix::zeros(n, n);
        for i in 0..n {
            let mut force = ic[i] * self.nodes[i].joint.subspace();
            a[(i, i)] = self.nodes[i].joint.subspace().dot(&force);
            let mut j = i;
            while let Some(p) = self.nodes[j].parent {
                force = x[j].transpose() * force;
                j = p;
                let v = self.nodes[j].joint.subspace().dot(&force);
                a[(i, j)] = v;
                a[(j, i)] = v;
            }
        }
        a
    }

    /// g(q): the torques that hold the tree still against gravity.
    pub fn gravity_torques(&self, q: &[f64]) -> Vec<f64> {
        let zero = vec![0.0; self.len()];
        self.rnea(q, &zero, &zero)
    }

    /// C(q,q̇)q̇ + g(q): the bias of inverse dynamics at zero acceleration.
    pub fn bias(&self, q: &[f64], qd: &[f64]) -> Vec<f64> {
        self.rnea(q, qd, &vec![0.0; self.len()])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arm() -> (Wmm, Tree) {
        let src = include_str!("../../examples/robots/unicycle_castor_6r.ron");
        let m = crate::robot::load(src).expect("valid");
        let t = Tree::arm(&m);
        (m, t)
    }

    #[test]
    fn inertia_is_symmetric_positive_definite_and_consistent_with_rnea() {
        let (_, t) = arm();
        let q = [0.3, -0.4, 1.1, 0.2, -0.7, 0.5];
        let qd = [0.1, -0.3, 0.2, 0.5, -0.1, 0.4];
        let a = t.crba(&q);
        assert!((&a - a.transpose()).amax() < 1e-14);
        assert!(a.clone().cholesky().is_some());
        // RNEA is linear in q̈ with slope A.
        let b = t.bias(&q, &qd);
        for k in 0..6 {
            let mut e = [0.0; 6];
            e[k] = 1.0;
            let tau = t.rnea(&q, &qd, &e);
            for r in 0..6 {
                assert!((tau[r] - b[r] - a[(r, k)]).abs() < 1e-12);
            }
        }
    }
}
