//! Rigid-body dynamics of a kinematic tree by spatial algebra (Featherstone 2008): the
//! recursive Newton–Euler algorithm (inverse dynamics, hence the bias C(q,q̇)q̇ + g(q)) and the
//! composite-rigid-body algorithm (the joint-space inertia A(q)).
//!
//! Spatial vectors are [angular ; linear], 6 × 1; a motion transform from a parent frame to a
//! child frame is X = [Eᵀ 0 ; −Eᵀ\[p\]× Eᵀ], E the child's orientation and p its origin in the
//! parent; forces go back with Xᵀ.
//!
//! [`Tree::arm`] is the fixed-base arm; [`Tree::whole`] the whole robot: the platform carried
//! by x, y and ϑ joints (world-frame velocities, as in q), every wheel's spin (and steering)
//! body, and the arm, with a map from tree coordinates to q. [`Reduced`] is eq. (27) of the
//! paper: Ā = SᵀAS, C̄u = Sᵀ(AṠu + C S u), ḡ = Sᵀg.

use nalgebra::{DMatrix, Isometry3, Matrix3, Matrix6, Vector3};

use crate::model::{Body, Coupling, JointKind, WheelKind, Wmm};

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
    /// The reflected inertia of the joint's drive ([`crate::model::Joint::armature`]): on
    /// the joint's own diagonal of A, and armature · q̈ in the inverse dynamics, as Pinocchio's
    /// `armature`. 0 but for the arm's joints.
    pub armature: f64,
}

/// A kinematic tree with one coordinate per node, nodes ordered parents first.
#[derive(Debug, Clone, PartialEq)]
pub struct Tree {
    pub nodes: Vec<Node>,
    /// Gravity in the base frame, m/s².
    pub gravity: Vector3<f64>,
    /// `coupling[i]`: node i's joint value from the robot's q, θ_i = scale q[coord] + offset
    /// (scale 1 except for the arm's mimic joints).
    pub coupling: Vec<Coupling>,
    /// `nodes_of[c]`: the nodes that q's coordinate c moves (one, or a joint and its mimics).
    nodes_of: Vec<Vec<usize>>,
}

pub mod stability;

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The spatial inertia of a body about its frame's origin, as a 6 × 6 matrix (for tests and
/// display; the algorithms use [`Composite`]).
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

/// A spatial inertia by its parts: mass, first moment h = m c and the rotational inertia
/// about the frame's origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Composite {
    pub mass: f64,
    pub h: Vector3<f64>,
    pub inertia: Matrix3<f64>,
}

impl Composite {
    pub fn of(b: &Body) -> Self {
        let c = skew(&b.com);
        Composite {
            mass: b.mass,
            h: b.com * b.mass,
            inertia: b.inertia - c * c * b.mass,
        }
    }

    /// I · (ω, v) = (I_o ω + h × v, m v − h × ω).
    fn apply(&self, w: &Vector3<f64>, v: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        (
            self.inertia * w + self.h.cross(v),
            v * self.mass - self.h.cross(w),
        )
    }

    /// This inertia, given in a child frame at (E, p), expressed in the parent frame.
    fn in_parent(&self, e: &Matrix3<f64>, p: &Vector3<f64>) -> Composite {
        let h = e * self.h;
        let (sp, sh) = (skew(p), skew(&h));
        Composite {
            mass: self.mass,
            h: h + p * self.mass,
            inertia: e * self.inertia * e.transpose() - sp * sp * self.mass - sp * sh - sh * sp,
        }
    }
}

impl std::ops::AddAssign for Composite {
    fn add_assign(&mut self, o: Composite) {
        self.mass += o.mass;
        self.h += o.h;
        self.inertia += o.inertia;
    }
}

/// Motion (ω, v) from the parent frame to a child at (E, p): (Eᵀω, Eᵀ(v + ω × p)).
fn motion_to_child(
    e: &Matrix3<f64>,
    p: &Vector3<f64>,
    w: &Vector3<f64>,
    v: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    (e.tr_mul(w), e.tr_mul(&(v + w.cross(p))))
}

/// Force (n, f) from a child at (E, p) to the parent frame: (E n + p × E f, E f).
fn force_to_parent(
    e: &Matrix3<f64>,
    p: &Vector3<f64>,
    n: &Vector3<f64>,
    f: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let ef = e * f;
    (e * n + p.cross(&ef), ef)
}

/// Appends the arm's joints to `nodes`, the first one a child of `base` (its placement
/// composed with the mount), each next one a child of the previous.
/// The last chain joint's link with `payload` (in the tool frame) joined to it; `None` for an
/// arm without joints.
fn tool_link(model: &Wmm, payload: Option<&Body>) -> Option<Body> {
    let last = model.arm.joints.last()?;
    Some(match payload {
        Some(p) => last.link.joined(p, &model.arm.tool),
        None => last.link.clone(),
    })
}

fn push_arm(model: &Wmm, base: Option<usize>, nodes: &mut Vec<Node>) {
    let first = nodes.len();
    for (k, j) in model.arm.joints.iter().enumerate() {
        let (parent, placement) = if k == 0 {
            (base, model.arm.mount * j.placement)
        } else {
            (Some(nodes.len() - 1), j.placement)
        };
        let axis = j.axis.into_inner();
        nodes.push(Node {
            parent,
            placement,
            joint: match j.kind {
                JointKind::Revolute => TreeJoint::Revolute { axis },
                JointKind::Prismatic => TreeJoint::Prismatic { axis },
            },
            body: j.link.clone(),
            armature: j.armature,
        });
    }
    if let (Some(last), Some(body)) = (
        nodes.get_mut(first..).and_then(<[Node]>::last_mut),
        tool_link(model, model.payload.as_ref()),
    ) {
        last.body = body;
    }
}

/// Per-node buffers of the recursive algorithms, sized once per tree.
#[derive(Debug, Clone)]
struct Scratch {
    rot: Vec<Matrix3<f64>>,
    pos: Vec<Vector3<f64>>,
    vw: Vec<Vector3<f64>>,
    vv: Vec<Vector3<f64>>,
    aw: Vec<Vector3<f64>>,
    av: Vec<Vector3<f64>>,
    /// The gravity field in each node's frame (kept apart so that the RNEA's accelerations
    /// survive [`Scratch::gravity_from_composites`]).
    gav: Vec<Vector3<f64>>,
    fn_: Vec<Vector3<f64>>,
    ff: Vec<Vector3<f64>>,
    ic: Vec<Composite>,
    /// Body inertias, computed once.
    body: Vec<Composite>,
    /// Placement rotations, once.
    place_rot: Vec<Matrix3<f64>>,
}

impl Scratch {
    fn new(tree: &Tree) -> Self {
        let n = tree.len();
        Scratch {
            rot: vec![Matrix3::identity(); n],
            pos: vec![Vector3::zeros(); n],
            vw: vec![Vector3::zeros(); n],
            vv: vec![Vector3::zeros(); n],
            aw: vec![Vector3::zeros(); n],
            av: vec![Vector3::zeros(); n],
            gav: vec![Vector3::zeros(); n],
            fn_: vec![Vector3::zeros(); n],
            ff: vec![Vector3::zeros(); n],
            ic: vec![
                Composite::of(&Body {
                    mass: 0.0,
                    com: Vector3::zeros(),
                    inertia: Matrix3::zeros()
                });
                n
            ],
            body: tree
                .nodes
                .iter()
                .map(|nd| Composite::of(&nd.body))
                .collect(),
            place_rot: tree
                .nodes
                .iter()
                .map(|nd| nd.placement.rotation.to_rotation_matrix().into_inner())
                .collect(),
        }
    }

    /// Each node's frame in its parent's at q: (E, p).
    fn transforms(&mut self, tree: &Tree, q: &[f64]) {
        for (i, nd) in tree.nodes.iter().enumerate() {
            let (pr, pt) = (&self.place_rot[i], nd.placement.translation.vector);
            match nd.joint {
                TreeJoint::Revolute { axis } => {
                    // Rodrigues: R = I + sin K + (1 − cos) K².
                    let (s, c) = q[i].sin_cos();
                    let k = skew(&axis);
                    self.rot[i] = pr * (Matrix3::identity() + k * s + k * k * (1.0 - c));
                    self.pos[i] = pt;
                }
                TreeJoint::Prismatic { axis } => {
                    self.rot[i] = *pr;
                    self.pos[i] = pt + pr * axis * q[i];
                }
            }
        }
    }

    /// RNEA: τ = A q̈ + C q̇ (+ g when `gravity`), tree coordinates; transforms at q are
    /// computed here.
    fn rnea(
        &mut self,
        tree: &Tree,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        gravity: bool,
        tau: &mut [f64],
    ) {
        self.transforms(tree, q);
        self.rnea_at(tree, qd, qdd, gravity, tau);
    }

    /// RNEA with the transforms already computed.
    fn rnea_at(&mut self, tree: &Tree, qd: &[f64], qdd: &[f64], gravity: bool, tau: &mut [f64]) {
        let g0 = if gravity {
            -tree.gravity
        } else {
            Vector3::zeros()
        };
        for (i, nd) in tree.nodes.iter().enumerate() {
            let (pw, pv, paw, pav) = match nd.parent {
                Some(p) => (self.vw[p], self.vv[p], self.aw[p], self.av[p]),
                None => (Vector3::zeros(), Vector3::zeros(), Vector3::zeros(), g0),
            };
            let (e, p) = (&self.rot[i], &self.pos[i]);
            let (mut w, mut v) = motion_to_child(e, p, &pw, &pv);
            let (mut aw, mut av) = motion_to_child(e, p, &paw, &pav);
            // S q̇ and v × S q̇.
            let (sw, sv) = match nd.joint {
                TreeJoint::Revolute { axis } => (axis * qd[i], Vector3::zeros()),
                TreeJoint::Prismatic { axis } => (Vector3::zeros(), axis * qd[i]),
            };
            match nd.joint {
                TreeJoint::Revolute { axis } => aw += axis * qdd[i],
                TreeJoint::Prismatic { axis } => av += axis * qdd[i],
            }
            // v_i × S q̇, with v_i = X v_p + S q̇: (X v_p) × S q̇ is the same, S q̇ × S q̇ = 0.
            aw += w.cross(&sw);
            av += w.cross(&sv) + v.cross(&sw);
            w += sw;
            v += sv;
            let inertia = &self.body[i];
            let (n1, f1) = inertia.apply(&aw, &av);
            let (hn, hf) = inertia.apply(&w, &v);
            self.vw[i] = w;
            self.vv[i] = v;
            self.aw[i] = aw;
            self.av[i] = av;
            // v ×* (I v) = (ω × h_n + v × h_f, ω × h_f)
            self.fn_[i] = n1 + w.cross(&hn) + v.cross(&hf);
            self.ff[i] = f1 + w.cross(&hf);
        }
        for i in (0..tree.len()).rev() {
            let nd = &tree.nodes[i];
            tau[i] = match nd.joint {
                TreeJoint::Revolute { axis } => axis.dot(&self.fn_[i]),
                TreeJoint::Prismatic { axis } => axis.dot(&self.ff[i]),
            } + nd.armature * qdd[i];
            if let Some(p) = nd.parent {
                let (n, f) = force_to_parent(&self.rot[i], &self.pos[i], &self.fn_[i], &self.ff[i]);
                self.fn_[p] += n;
                self.ff[p] += f;
            }
        }
    }

    /// g(q) from the composite inertias of the last [`Scratch::crba`]: at rest every body has
    /// the same (gravity) acceleration, so the force across joint i is the subtree's composite
    /// inertia times that acceleration, in frame i.
    fn gravity_from_composites(&mut self, tree: &Tree, tau: &mut [f64]) {
        let g0 = -tree.gravity;
        for (i, nd) in tree.nodes.iter().enumerate() {
            let pav = match nd.parent {
                Some(p) => self.gav[p],
                None => g0,
            };
            // A pure linear acceleration field: the angular part stays zero.
            self.gav[i] = self.rot[i].tr_mul(&pav);
            let (n, f) = self.ic[i].apply(&Vector3::zeros(), &self.gav[i]);
            tau[i] = match nd.joint {
                TreeJoint::Revolute { axis } => axis.dot(&n),
                TreeJoint::Prismatic { axis } => axis.dot(&f),
            };
        }
    }

    /// CRBA into `a` (tree coordinates), with the transforms already computed.
    fn crba(&mut self, tree: &Tree, a: &mut DMatrix<f64>) {
        let nt = tree.len();
        let a = a.as_mut_slice();
        self.ic.copy_from_slice(&self.body);
        for i in (0..tree.len()).rev() {
            if let Some(p) = tree.nodes[i].parent {
                let up = self.ic[i].in_parent(&self.rot[i], &self.pos[i]);
                self.ic[p] += up;
            }
        }
        for i in 0..tree.len() {
            let sub = |j: usize| match tree.nodes[j].joint {
                TreeJoint::Revolute { axis } => (axis, Vector3::zeros()),
                TreeJoint::Prismatic { axis } => (Vector3::zeros(), axis),
            };
            let (sw, sv) = sub(i);
            let (mut n, mut f) = self.ic[i].apply(&sw, &sv);
            a[i + i * nt] = sw.dot(&n) + sv.dot(&f) + tree.nodes[i].armature;
            let mut j = i;
            while let Some(p) = tree.nodes[j].parent {
                (n, f) = force_to_parent(&self.rot[j], &self.pos[j], &n, &f);
                j = p;
                let (sw, sv) = sub(j);
                let x = sw.dot(&n) + sv.dot(&f);
                a[i + j * nt] = x;
                a[j + i * nt] = x;
            }
        }
    }
}

impl Tree {
    /// The fixed-base arm of a robot: its base at the mount, the platform held still, gravity
    /// along −z of the platform frame.
    pub fn arm(model: &Wmm) -> Tree {
        let mut nodes = Vec::new();
        push_arm(model, None, &mut nodes);
        Tree::new(
            nodes,
            (0..model.n_chain()).map(|j| model.coupling(j)).collect(),
        )
    }

    /// The whole robot as a tree over its full q (n coordinates): x, y (massless prismatic
    /// joints along the world axes), ϑ (the platform body), each wheel (a steering body about
    /// the vertical axis for steerable and castor wheels, then a spin body about the axle), and
    /// the arm on the platform. Wheels carry only their spin and steering inertias (their mass
    /// is part of the platform's); a wheel's centre is at its radius above the ground.
    pub fn whole(model: &Wmm) -> Tree {
        let massless = Body {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        };
        let about = |axis: Vector3<f64>, inertia: f64| Body {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: axis * axis.transpose() * inertia,
        };
        let p = model.platform_index();
        let one = |coord: usize| Coupling {
            coord,
            scale: 1.0,
            offset: 0.0,
        };
        let mut nodes = vec![
            Node {
                parent: None,
                placement: Isometry3::identity(),
                joint: TreeJoint::Prismatic { axis: Vector3::x() },
                body: massless.clone(),
                armature: 0.0,
            },
            Node {
                parent: Some(0),
                placement: Isometry3::identity(),
                joint: TreeJoint::Prismatic { axis: Vector3::y() },
                body: massless,
                armature: 0.0,
            },
            Node {
                parent: Some(1),
                placement: Isometry3::identity(),
                joint: TreeJoint::Revolute { axis: Vector3::z() },
                body: model.platform.clone(),
                armature: 0.0,
            },
        ];
        let mut coord: Vec<Coupling> = [p, p + 1, p + 2].map(one).to_vec();
        let (mut k_oc, mut k_c) = (0, 0);
        for (i, w) in model.wheels.iter().enumerate() {
            let (sa, ca) = w.alpha.sin_cos();
            let at = Isometry3::translation(w.l * ca, w.l * sa, w.r);
            let steer_coord = match w.kind {
                WheelKind::Castor { .. } => {
                    k_oc += 1;
                    Some(model.castor_index() + k_oc - 1)
                }
                WheelKind::Steerable => {
                    k_c += 1;
                    Some(model.steer_index() + k_c - 1)
                }
                WheelKind::Fixed | WheelKind::Swedish { .. } => None,
            };
            match steer_coord {
                None => {
                    // Axle along (cos(α+β), sin(α+β)): the no-skid direction.
                    let (sab, cab) = (w.alpha + w.beta).sin_cos();
                    let axle = Vector3::new(cab, sab, 0.0);
                    nodes.push(Node {
                        parent: Some(2),
                        placement: at,
                        joint: TreeJoint::Revolute { axis: axle },
                        body: about(axle, w.spin_inertia),
                        armature: 0.0,
                    });
                    coord.push(one(model.spin_index() + i));
                }
                Some(c) => {
                    // The steering body turns by β about the vertical axis at (l, α); in its
                    // frame the axle is along (cos α, sin α) and a castor's wheel trails the
                    // axis by d along (sin α, −cos α).
                    nodes.push(Node {
                        parent: Some(2),
                        placement: at,
                        joint: TreeJoint::Revolute { axis: Vector3::z() },
                        body: about(Vector3::z(), w.steer_inertia),
                        armature: 0.0,
                    });
                    coord.push(one(c));
                    let trail = match w.kind {
                        WheelKind::Castor { d } => Vector3::new(sa, -ca, 0.0) * d,
                        _ => Vector3::zeros(),
                    };
                    let axle = Vector3::new(ca, sa, 0.0);
                    nodes.push(Node {
                        parent: Some(nodes.len() - 1),
                        placement: Isometry3::translation(trail.x, trail.y, trail.z),
                        joint: TreeJoint::Revolute { axis: axle },
                        body: about(axle, w.spin_inertia),
                        armature: 0.0,
                    });
                    coord.push(one(model.spin_index() + i));
                }
            }
        }
        push_arm(model, Some(2), &mut nodes);
        coord.extend((0..model.n_chain()).map(|j| model.coupling(j)));
        Tree::new(nodes, coord)
    }

    fn new(nodes: Vec<Node>, coupling: Vec<Coupling>) -> Tree {
        let n = coupling.iter().map(|c| c.coord + 1).max().unwrap_or(0);
        let mut nodes_of = vec![Vec::new(); n];
        for (k, c) in coupling.iter().enumerate() {
            nodes_of[c.coord].push(k);
        }
        Tree {
            nodes,
            gravity: Vector3::new(0.0, 0.0, -9.81),
            coupling,
            nodes_of,
        }
    }

    /// The payload the tool carries from now on (in the tool frame; `None`: nothing), on the
    /// last link of `model`'s arm, which must be this tree's last node ([`Tree::arm`],
    /// [`Tree::whole`]). A [`DynWorkspace`] of this tree then needs [`DynWorkspace::set_bodies`].
    pub fn set_payload(&mut self, model: &Wmm, payload: Option<&Body>) {
        if let (Some(last), Some(body)) = (self.nodes.last_mut(), tool_link(model, payload)) {
            last.body = body;
        }
    }

    /// The tree node of q's coordinate `qi` (the first, for a joint with mimics).
    pub fn index_of(&self, qi: usize) -> usize {
        self.nodes_of[qi][0]
    }

    /// The nodes q's coordinate `qi` moves.
    pub fn nodes_of(&self, qi: usize) -> &[usize] {
        &self.nodes_of[qi]
    }

    /// The number of q's coordinates the tree reads.
    pub fn n_q(&self) -> usize {
        self.nodes_of.len()
    }

    /// Tree coordinates from the robot's q: θ_i = scale q[coord] + offset.
    pub fn gather(&self, q: &[f64]) -> Vec<f64> {
        self.coupling
            .iter()
            .map(|c| c.scale * q[c.coord] + c.offset)
            .collect()
    }

    /// Tree rates (or accelerations) from the robot's q̇ (q̈): θ̇_i = scale q̇[coord].
    pub fn gather_rates(&self, qd: &[f64]) -> Vec<f64> {
        self.coupling
            .iter()
            .map(|c| c.scale * qd[c.coord])
            .collect()
    }

    /// Tᵀ a T: a tree-coordinate matrix in the robot's q order (n × n), T = ∂θ/∂q.
    pub fn to_q(&self, a: &DMatrix<f64>) -> DMatrix<f64> {
        let n = self.n_q();
        let mut out = DMatrix::zeros(n, n);
        for (i, ci) in self.coupling.iter().enumerate() {
            for (j, cj) in self.coupling.iter().enumerate() {
                out[(ci.coord, cj.coord)] += ci.scale * cj.scale * a[(i, j)];
            }
        }
        out
    }

    /// A(q) in the robot's q order (n × n).
    pub fn inertia_q(&self, q: &[f64]) -> DMatrix<f64> {
        self.to_q(&self.crba(&self.gather(q)))
    }

    /// RNEA in the robot's q order: τ = A q̈ + C q̇ + g (generalised forces Tᵀ τ_tree).
    pub fn rnea_q(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> Vec<f64> {
        let tau = self.rnea(
            &self.gather(q),
            &self.gather_rates(qd),
            &self.gather_rates(qdd),
        );
        let mut out = vec![0.0; self.n_q()];
        for (c, t) in self.coupling.iter().zip(tau) {
            out[c.coord] += c.scale * t;
        }
        out
    }

    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Inverse dynamics by RNEA: τ = A(q) q̈ + C(q,q̇) q̇ + g(q) (tree coordinates).
    pub fn rnea(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> Vec<f64> {
        let mut ws = Scratch::new(self);
        let mut tau = vec![0.0; self.len()];
        ws.rnea(self, q, qd, qdd, true, &mut tau);
        tau
    }

    /// The wrench (moment, force) the fixed base must exert on the tree for the motion
    /// (q, q̇, q̈) against gravity, in the base frame about its origin (tree coordinates): the
    /// rate of change of the tree's momentum less its weight. For the whole robot
    /// ([`Tree::whole`]) the base is the ground and the x, y, ϑ joints transmit none of it but
    /// their own components: the rest is the ground's reaction ([`stability`]).
    pub fn base_wrench(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> (Vector3<f64>, Vector3<f64>) {
        let mut ws = Scratch::new(self);
        let mut tau = vec![0.0; self.len()];
        ws.rnea(self, q, qd, qdd, true, &mut tau);
        let mut out = (Vector3::zeros(), Vector3::zeros());
        for (i, nd) in self.nodes.iter().enumerate() {
            if nd.parent.is_none() {
                let (n, f) = force_to_parent(&ws.rot[i], &ws.pos[i], &ws.fn_[i], &ws.ff[i]);
                out.0 += n;
                out.1 += f;
            }
        }
        out
    }

    /// Each node's frame in the base frame at q (tree coordinates).
    pub fn poses(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        let mut ws = Scratch::new(self);
        ws.transforms(self, q);
        let mut out: Vec<Isometry3<f64>> = Vec::with_capacity(self.len());
        for (i, nd) in self.nodes.iter().enumerate() {
            // The transforms' rotations are orthonormal to rounding (a placement's times a
            // Rodrigues rotation): the closed-form conversion, not the iterative projection
            // (`from_matrix`, a sixth of a stability-watching run's time).
            let local = Isometry3::from_parts(
                nalgebra::Translation3::from(ws.pos[i]),
                nalgebra::UnitQuaternion::from_rotation_matrix(
                    &nalgebra::Rotation3::from_matrix_unchecked(ws.rot[i]),
                ),
            );
            let pose = match nd.parent {
                Some(p) => out[p] * local,
                None => local,
            };
            out.push(pose);
        }
        out
    }

    /// The joint-space inertia A(q) by CRBA (tree coordinates).
    pub fn crba(&self, q: &[f64]) -> DMatrix<f64> {
        let mut ws = Scratch::new(self);
        let mut a = DMatrix::zeros(self.len(), self.len());
        ws.transforms(self, q);
        ws.crba(self, &mut a);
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

/// The reduced dynamics (27) at (q, u): Ā u̇ + C̄u + ḡ = Γ̄.
#[derive(Debug, Clone, PartialEq)]
pub struct Reduced {
    /// Ā = SᵀAS (ndof × ndof), symmetric positive definite.
    pub a_bar: DMatrix<f64>,
    /// C̄u = Sᵀ(AṠu + C S u).
    pub c_bar_u: nalgebra::DVector<f64>,
    /// ḡ = Sᵀ g.
    pub g_bar: nalgebra::DVector<f64>,
    /// A(q), n × n, in q order.
    pub a: DMatrix<f64>,
}

/// Evaluates the reduced dynamics of `model` (its whole-body `tree`) at q with inputs u.
/// Allocates its result; a control loop keeps a [`DynWorkspace`] instead.
pub fn reduced(model: &Wmm, tree: &Tree, q: &[f64], u: &[f64]) -> Reduced {
    use nalgebra::DVector;
    let mut ws = DynWorkspace::new(model, tree);
    ws.reduced(model, tree, q, u);
    let a = tree.to_q(&ws.tree_a);
    Reduced {
        a_bar: ws.a_bar.clone(),
        c_bar_u: DVector::from_column_slice(&ws.c_bar_u),
        g_bar: DVector::from_column_slice(&ws.g_bar),
        a,
    }
}

/// Buffers for evaluating the reduced dynamics every tick without allocating.
#[derive(Debug, Clone)]
pub struct DynWorkspace {
    scratch: Scratch,
    q_t: Vec<f64>,
    qd_t: Vec<f64>,
    qdd_t: Vec<f64>,
    zero_t: Vec<f64>,
    /// A in tree coordinates (see [`Tree::coord`]).
    pub tree_a: DMatrix<f64>,
    /// The last RNEA result, tree coordinates.
    pub tree_tau: Vec<f64>,
    tau_g: Vec<f64>,
    sigma: DMatrix<f64>,
    s: DMatrix<f64>,
    qd: Vec<f64>,
    sdu: Vec<f64>,
    /// A S with tree rows.
    a_s: DMatrix<f64>,
    /// The structural non-zeros of S: (row in q, column).
    s_nz: Vec<(usize, usize)>,
    /// Ā, C̄u, ḡ of the last [`DynWorkspace::reduced`].
    pub a_bar: DMatrix<f64>,
    pub c_bar_u: Vec<f64>,
    pub g_bar: Vec<f64>,
}

impl DynWorkspace {
    /// Reads the bodies of `tree` again (after [`Tree::set_payload`]), without allocating.
    pub fn set_bodies(&mut self, tree: &Tree) {
        for (c, nd) in self.scratch.body.iter_mut().zip(&tree.nodes) {
            *c = Composite::of(&nd.body);
        }
    }

    pub fn new(model: &Wmm, tree: &Tree) -> Self {
        let (n, ndof) = (model.n(), model.ndof());
        let (nm, dm) = (model.n_arm(), model.delta_mob());
        let mut s_nz: Vec<(usize, usize)> = (0..nm).map(|j| (j, j)).collect();
        let mobile_rows = model
            .platform_range()
            .chain(model.spin_index()..model.steer_index());
        for r in mobile_rows {
            s_nz.extend((0..dm).map(|c| (r, nm + c)));
        }
        s_nz.extend((0..model.delta_st()).map(|k| (model.steer_index() + k, nm + dm + k)));
        Self::sized(tree, n, ndof, dm, s_nz)
    }

    /// A workspace for a tree alone (no reduction), e.g. the fixed-base arm.
    pub fn new_arm(tree: &Tree) -> Self {
        Self::sized(tree, 0, 0, 0, Vec::new())
    }

    fn sized(tree: &Tree, n: usize, ndof: usize, dm: usize, s_nz: Vec<(usize, usize)>) -> Self {
        let nt = tree.len();
        DynWorkspace {
            scratch: Scratch::new(tree),
            q_t: vec![0.0; nt],
            qd_t: vec![0.0; nt],
            qdd_t: vec![0.0; nt],
            zero_t: vec![0.0; nt],
            tree_a: DMatrix::zeros(nt, nt),
            tree_tau: vec![0.0; nt],
            tau_g: vec![0.0; nt],
            sigma: DMatrix::zeros(if n == 0 { 0 } else { 3 }, dm),
            s: DMatrix::zeros(n, ndof),
            qd: vec![0.0; n],
            sdu: vec![0.0; n],
            a_s: DMatrix::zeros(nt, ndof),
            s_nz,
            a_bar: DMatrix::zeros(ndof, ndof),
            c_bar_u: vec![0.0; ndof],
            g_bar: vec![0.0; ndof],
        }
    }

    /// CRBA and RNEA (q̈ = 0, with gravity) of the tree at (q, q̇) in tree coordinates: A into
    /// `tree_a`, C q̇ + g into `tree_tau`. Allocates nothing.
    pub fn crba_rnea(&mut self, tree: &Tree, q: &[f64], qd: &[f64]) {
        self.scratch.transforms(tree, q);
        self.scratch.crba(tree, &mut self.tree_a);
        self.scratch
            .rnea_at(tree, qd, &self.zero_t, true, &mut self.tree_tau);
    }

    /// Ā = SᵀAS, C̄u = Sᵀ(AṠu + C S u), ḡ = Sᵀg at (q, u) into `a_bar`, `c_bar_u`, `g_bar`:
    /// one RNEA at (q̇ = Su, q̈ = Ṡu), one CRBA whose composite inertias also give g, and
    /// products over the structural non-zeros of S. Allocates nothing.
    pub fn reduced(&mut self, model: &Wmm, tree: &Tree, q: &[f64], u: &[f64]) {
        model.sigma_into(q, &mut self.sigma);
        model.s_into(q, &self.sigma, &mut self.s);
        self.qd.fill(0.0);
        for &(r, c) in &self.s_nz {
            self.qd[r] += self.s[(r, c)] * u[c];
        }
        model.s_dot_u_into(q, u, &self.qd, &self.sigma, &mut self.sdu);
        for (k, c) in tree.coupling.iter().enumerate() {
            self.q_t[k] = c.scale * q[c.coord] + c.offset;
            self.qd_t[k] = c.scale * self.qd[c.coord];
            self.qdd_t[k] = c.scale * self.sdu[c.coord];
        }
        self.scratch.transforms(tree, &self.q_t);
        self.scratch
            .rnea_at(tree, &self.qd_t, &self.qdd_t, true, &mut self.tree_tau);
        self.scratch.crba(tree, &mut self.tree_a);
        self.scratch.gravity_from_composites(tree, &mut self.tau_g);
        // Rows of S in tree order: S_tree[k] = scale_k S[coord[k]]. Column-major slices: (r, c)
        // at r + c · rows.
        let nt = tree.len();
        let ndof = self.a_bar.ncols();
        let (ta, sm) = (self.tree_a.as_slice(), self.s.as_slice());
        let n = self.s.nrows();
        let a_s = self.a_s.as_mut_slice();
        a_s.fill(0.0);
        for &(r, c) in &self.s_nz {
            for &k in tree.nodes_of(r) {
                let f = tree.coupling[k].scale * sm[r + c * n];
                for (o, &a) in a_s[c * nt..(c + 1) * nt]
                    .iter_mut()
                    .zip(&ta[k * nt..(k + 1) * nt])
                {
                    *o += a * f;
                }
            }
        }
        let a_bar = self.a_bar.as_mut_slice();
        a_bar.fill(0.0);
        self.c_bar_u.fill(0.0);
        self.g_bar.fill(0.0);
        for &(r, c1) in &self.s_nz {
            for &k in tree.nodes_of(r) {
                let f = tree.coupling[k].scale * sm[r + c1 * n];
                for c2 in 0..ndof {
                    a_bar[c1 + c2 * ndof] += f * a_s[k + c2 * nt];
                }
                self.c_bar_u[c1] += f * (self.tree_tau[k] - self.tau_g[k]);
                self.g_bar[c1] += f * self.tau_g[k];
            }
        }
    }
}

impl DynWorkspace {
    /// The acceleration, in the world frame, of the point `point` (in node `node`'s frame) of
    /// the last [`DynWorkspace::reduced`] pass with u̇ = 0: its RNEA ran at (q̇ = Su, q̈ = Ṡu),
    /// so this is J̄̇u for that point, the bias acceleration of computed torque. The spatial
    /// acceleration (α, a) at the node's origin gives the point's classical acceleration
    /// a + α × r + ω × (v + ω × r); the RNEA's gravity offset (a base acceleration of −g) is
    /// removed. Allocates nothing.
    pub fn point_bias_acceleration(
        &self,
        tree: &Tree,
        node: usize,
        point: &Vector3<f64>,
    ) -> Vector3<f64> {
        let sc = &self.scratch;
        let (w, v) = (sc.vw[node], sc.vv[node]);
        let local = sc.av[node] + sc.aw[node].cross(point) + w.cross(&(v + w.cross(point)));
        let mut rot = sc.rot[node];
        let mut at = tree.nodes[node].parent;
        while let Some(p) = at {
            rot = sc.rot[p] * rot;
            at = tree.nodes[p].parent;
        }
        rot * local + tree.gravity
    }

    /// The angular velocity of `node` and its angular acceleration at u̇ = 0 (J̄̇_ω u), world
    /// frame, from the last [`DynWorkspace::reduced`] pass. Allocates nothing.
    pub fn body_bias_rotation(&self, tree: &Tree, node: usize) -> (Vector3<f64>, Vector3<f64>) {
        let sc = &self.scratch;
        let mut rot = sc.rot[node];
        let mut at = tree.nodes[node].parent;
        while let Some(p) = at {
            rot = sc.rot[p] * rot;
            at = tree.nodes[p].parent;
        }
        (rot * sc.vw[node], rot * sc.aw[node])
    }
}

impl Reduced {
    /// A_m: the arm block of Ā (n_m × n_m), the fixed-base arm inertia.
    pub fn a_m(&self, model: &Wmm) -> DMatrix<f64> {
        let nm = model.n_arm();
        self.a_bar.view((0, 0), (nm, nm)).into_owned()
    }

    /// Ā_p/m: the coupling of the arm rates with the platform inputs (n_m × (δ_mob + δ_st)).
    pub fn a_pm(&self, model: &Wmm) -> DMatrix<f64> {
        let nm = model.n_arm();
        self.a_bar
            .view((0, nm), (nm, model.delta_man()))
            .into_owned()
    }

    /// Ā_p + Ā_mp: the platform-input block ((δ_mob + δ_st) × (δ_mob + δ_st)), the platform's
    /// and wheels' own inertia plus what the arm adds to it.
    pub fn a_p(&self, model: &Wmm) -> DMatrix<f64> {
        let nm = model.n_arm();
        let dm = model.delta_man();
        self.a_bar.view((nm, nm), (dm, dm)).into_owned()
    }
}

/// One actuated axis: an arm joint, a driven wheel spin or a steering motor.
#[derive(Debug, Clone, PartialEq)]
pub struct Actuator {
    pub name: String,
    /// Index in q of the coordinate it drives.
    pub coord: usize,
}

/// The actuated axes of a robot, in the order of Γ: arm joints, driven wheel spins (file
/// order), steering motors (steerable wheels, in β_c order).
pub fn actuators(model: &Wmm) -> Vec<Actuator> {
    let mut out: Vec<Actuator> = (0..model.n_arm())
        .map(|k| Actuator {
            name: model.arm_joint(k).name.clone(),
            coord: k,
        })
        .collect();
    for (i, w) in model.wheels.iter().enumerate() {
        if w.actuated {
            out.push(Actuator {
                name: format!("{} spin", w.name),
                coord: model.spin_index() + i,
            });
        }
    }
    for (k, &i) in model.steerable().iter().enumerate() {
        if model.wheels[i].steer_actuated {
            out.push(Actuator {
                name: format!("{} steering", model.wheels[i].name),
                coord: model.steer_index() + k,
            });
        }
    }
    out
}

/// M (n × n_act): generalized forces in q from actuator torques Γ.
pub fn actuation_matrix(model: &Wmm) -> DMatrix<f64> {
    let acts = actuators(model);
    let mut m = DMatrix::zeros(model.n(), acts.len());
    for (k, a) in acts.iter().enumerate() {
        m[(a.coord, k)] = 1.0;
    }
    m
}

/// A robot whose actuators cannot produce every reduced generalized force.
#[derive(Debug, Clone, PartialEq)]
pub struct Underactuated {
    /// rank of M̄ = SᵀM, below ndof.
    pub rank: usize,
    pub ndof: usize,
}

impl std::fmt::Display for Underactuated {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the actuators span {} of the {} control inputs: the robot is underactuated",
            self.rank, self.ndof
        )
    }
}

impl std::error::Error for Underactuated {}

/// M̄ = SᵀM (ndof × n_act): reduced generalized forces from actuator torques, Γ̄ = M̄ Γ.
pub fn mbar(model: &Wmm, q: &[f64]) -> DMatrix<f64> {
    model.s(q).transpose() * actuation_matrix(model)
}

/// B̄ᵀ f_c (ndof values): the reduced generalized force of a force `f` (N, world frame) applied
/// at the end-effector's tool point; zero on the steering inputs.
pub fn contact_term(model: &Wmm, q: &[f64], f: &Vector3<f64>) -> nalgebra::DVector<f64> {
    let jbar = model.op_jbar(q, crate::model::Operational::Position);
    let mut out = nalgebra::DVector::zeros(model.ndof());
    let t = jbar.transpose() * f;
    out.rows_mut(0, t.len()).copy_from(&t);
    out
}

/// Computed torque (eq. 28): Γ_op = M̄⋆ (Ā u̇ + C̄u + ḡ + B̄ᵀf_c) with M̄ = SᵀM and M̄⋆ its
/// minimum-norm right inverse M̄ᵀ(M̄M̄ᵀ)⁻¹ (the exact inverse when M̄ is square). `rhs` is the
/// bracket (ndof values).
pub fn computed_torque(
    mbar: &DMatrix<f64>,
    rhs: &nalgebra::DVector<f64>,
) -> Result<nalgebra::DVector<f64>, Underactuated> {
    let gram = mbar * mbar.transpose();
    let ndof = mbar.nrows();
    let rank = gram
        .clone()
        .svd(false, false)
        .rank(1e-9 * gram.amax().max(1.0));
    match gram.cholesky() {
        Some(c) if rank == ndof => Ok(mbar.transpose() * c.solve(rhs)),
        _ => Err(Underactuated { rank, ndof }),
    }
}

/// The torque-space null-space projector I − B̄ᵀ (B̄Ā⁻¹B̄ᵀ)⁻¹ B̄ Ā⁻¹ with the inertia-weighted
/// (dynamically consistent) generalized inverse: torques Γ̄0 projected by it produce no
/// operational acceleration (B̄ Ā⁻¹ N Γ̄0 = 0).
pub fn torque_null_projector(a_bar: &DMatrix<f64>, bbar: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a_bar.nrows();
    let Some(ch) = a_bar.clone().cholesky() else {
        return DMatrix::identity(n, n);
    };
    let ainv_bt = ch.solve(&bbar.transpose());
    let lambda_inv = bbar * &ainv_bt;
    let Some(l) = lambda_inv.cholesky() else {
        return DMatrix::identity(n, n);
    };
    // B̄ᵀ (B̄Ā⁻¹B̄ᵀ)⁻¹ (Ā⁻¹B̄ᵀ)ᵀ, Ā symmetric.
    DMatrix::identity(n, n) - bbar.transpose() * l.solve(&ainv_bt.transpose())
}

/// R(q) = J̄ Ā⁻¹ J̄ᵀ for the end-effector's linear velocity (3 × 3): the operational inverse
/// inertia seen by an impact.
pub fn operational_inverse_inertia(
    model: &Wmm,
    q: &[f64],
    a_bar: &DMatrix<f64>,
) -> nalgebra::Matrix3<f64> {
    let jbar = model.op_jbar(q, crate::model::Operational::Position);
    let mut j = DMatrix::zeros(3, model.ndof());
    j.view_mut((0, 0), (3, jbar.ncols())).copy_from(&jbar);
    let r = match a_bar.clone().cholesky() {
        Some(ch) => &j * ch.solve(&j.transpose()),
        None => DMatrix::zeros(3, 3),
    };
    nalgebra::Matrix3::from_fn(|i, k| r[(i, k)])
}

/// The impact force F̂ = (1 + e) vᵀn / (nᵀ R n) of the end-effector meeting a surface of unit
/// normal `n` at velocity `v` with restitution `e` (N).
pub fn impact_force(r: &nalgebra::Matrix3<f64>, v: &Vector3<f64>, n: &Vector3<f64>, e: f64) -> f64 {
    (1.0 + e) * v.dot(n) / n.dot(&(r * n))
}

/// The wheel/ground reactions λ of eq. (25), A q̈ + C q̇ + g + Bᵀf_c = MΓ + Dᵀλ, for the motion
/// (q, u, u̇) under torques Γ, with `contact` = Bᵀf_c (n values, zero without contact): the
/// least-squares λ (the minimum-norm one when the wheels over-constrain the platform), exact
/// when the motion obeys the reduced dynamics.
pub fn wheel_reactions(
    model: &Wmm,
    tree: &Tree,
    q: &[f64],
    u: &[f64],
    udot: &[f64],
    gamma: &[f64],
    contact: &nalgebra::DVector<f64>,
) -> nalgebra::DVector<f64> {
    use nalgebra::DVector;
    let s = model.s(q);
    let qd = &s * DVector::from_column_slice(u);
    let qdd = &s * DVector::from_column_slice(udot) + model.s_dot_u(q, u);
    let tau = DVector::from_vec(tree.rnea_q(q, qd.as_slice(), qdd.as_slice()));
    let rhs = tau + contact - actuation_matrix(model) * DVector::from_column_slice(gamma);
    // Dᵀ λ = rhs in least squares, by SVD: D's rows are dependent whenever several wheels
    // share an axle (the unicycle's two no-skid rows are equal), and λ is then statically
    // indeterminate; this is the minimum-norm solution.
    let dt = model.d(q).transpose();
    let rows = dt.ncols();
    dt.svd(true, true)
        .solve(&rhs, 1e-12)
        .unwrap_or_else(|_| DVector::zeros(rows))
}

/// The impact-reduction criterion ρ(q) = nᵀR(q)n = nᵀ J̄ Ā⁻¹ J̄ᵀ n (J̄ of the tool's linear
/// velocity) and its analytic gradient over q, allocation-free. Maximising ρ minimises the
/// impact force F̂ = (1 + e) vᵀn / ρ.
///
/// With b = J̄ᵀn and a = Ā⁻¹b: ∂ρ/∂q_k = 2 aᵀ(∂J̄_kᵀ n) − aᵀ ∂Ā_k a, and for Ā = SᵀAS,
/// aᵀ∂Ā_k a = 2 (∂S_k a)ᵀ(A v) + vᵀ∂A_k v with v = S a. Over the tree in world coordinates
/// (motion subspaces S_i, body velocities V_i of the joint rates v, composite momenta h_i of
/// the subtrees): (A v)_i = S_i · h_i and vᵀ∂A_k v = 2 (V_parent(k) × S_k) · h_k (the
/// derivative of the kinetic energy at fixed rates). ∂S_k a is Ṡ a along q̇ = e_k
/// ([`Wmm::s_dot_u_into`] is linear in q̇) and ∂J̄_k is [`Wmm::jbar_derivative_into`].
#[derive(Debug, Clone)]
pub struct ImpactWorkspace {
    tree: Tree,
    dynamics: DynWorkspace,
    j3: DMatrix<f64>,
    /// J̄ of the tool's linear velocity, 3 × ndof (zero steering columns).
    jbar3: DMatrix<f64>,
    /// Ā, then its Cholesky factor.
    l: DMatrix<f64>,
    b: Vec<f64>,
    a: Vec<f64>,
    /// v = S a (q coordinates), A v, ∂S_k a, e_k.
    v: Vec<f64>,
    av: Vec<f64>,
    ds: Vec<f64>,
    unit: Vec<f64>,
    sigma: DMatrix<f64>,
    dj: DMatrix<f64>,
    /// Per tree node, in the world: frame, motion subspace (ω; v at the origin), body
    /// velocity, composite momentum (angular about the origin; linear).
    frames: Vec<Isometry3<f64>>,
    subspace: Vec<[Vector3<f64>; 2]>,
    velocity: Vec<[Vector3<f64>; 2]>,
    momentum: Vec<[Vector3<f64>; 2]>,
}

impl ImpactWorkspace {
    pub fn new(model: &Wmm) -> Self {
        let tree = Tree::whole(model);
        let dynamics = DynWorkspace::new(model, &tree);
        let (n, ndof, nt) = (model.n(), model.ndof(), tree.len());
        let nmob = model.n_arm() + model.delta_mob();
        let zero = [Vector3::zeros(); 2];
        ImpactWorkspace {
            dynamics,
            j3: DMatrix::zeros(3, n),
            jbar3: DMatrix::zeros(3, ndof),
            l: DMatrix::zeros(ndof, ndof),
            b: vec![0.0; ndof],
            a: vec![0.0; ndof],
            v: vec![0.0; n],
            av: vec![0.0; n],
            ds: vec![0.0; n],
            unit: vec![0.0; n],
            sigma: DMatrix::zeros(3, model.delta_mob()),
            dj: DMatrix::zeros(6, nmob),
            frames: vec![Isometry3::identity(); nt],
            subspace: vec![zero; nt],
            velocity: vec![zero; nt],
            momentum: vec![zero; nt],
            tree,
        }
    }

    /// ρ at q for the unit normal `n`; with `grad`, ∂ρ/∂q into it (n values). `frames` and `s`
    /// are the kinematic workspace's at q. Returns 0 (and a zero gradient) where Ā is not
    /// positive definite.
    pub fn evaluate(
        &mut self,
        model: &Wmm,
        frames: &[Isometry3<f64>],
        s: &DMatrix<f64>,
        q: &[f64],
        n: &Vector3<f64>,
        grad: Option<&mut [f64]>,
    ) -> f64 {
        let ndof = model.ndof();
        let nmob = model.n_arm() + model.delta_mob();
        // Ā (the velocity terms are not needed: u = 0).
        self.a.fill(0.0);
        self.dynamics.reduced(model, &self.tree, q, &self.a);
        model.jacobian_into(frames, &[0, 1, 2], &mut self.j3);
        // J̄ = J S on every input (the steering columns of S only move wheel coordinates,
        // which J ignores: they stay zero).
        self.j3.mul_to(s, &mut self.jbar3);
        for c in 0..ndof {
            self.b[c] = (0..3).map(|r| self.jbar3[(r, c)] * n[r]).sum();
        }
        // a = Ā⁻¹ b by Cholesky, in place.
        self.l.copy_from(&self.dynamics.a_bar);
        if !crate::linalg::cholesky_in_place(&mut self.l) {
            if let Some(g) = grad {
                g.fill(0.0);
            }
            return 0.0;
        }
        self.a.copy_from_slice(&self.b);
        crate::linalg::cholesky_solve(&self.l, &mut self.a);
        let rho: f64 = self.a.iter().zip(&self.b).map(|(a, b)| a * b).sum();
        let Some(grad) = grad else {
            return rho;
        };
        // v = S a, the world pass over the tree, A v.
        for (r, out) in self.v.iter_mut().enumerate() {
            *out = (0..ndof).map(|c| s[(r, c)] * self.a[c]).sum();
        }
        self.world_pass(model, q);
        self.av.fill(0.0);
        for (i, c) in self.tree.coupling.iter().enumerate() {
            let [w, lin] = &self.subspace[i];
            let [hn, hf] = &self.momentum[i];
            self.av[c.coord] += c.scale * (w.dot(hn) + lin.dot(hf));
        }
        // The drives' armatures, which the bodies' momenta do not hold.
        for (nd, c) in self.tree.nodes.iter().zip(&self.tree.coupling) {
            self.av[c.coord] += c.scale * c.scale * nd.armature * self.v[c.coord];
        }
        grad.fill(0.0);
        model.sigma_into(q, &mut self.sigma);
        let nt = self.tree.len();
        for k in 0..nt {
            let c = self.tree.coupling[k];
            // vᵀ ∂A_c v = 2 (V_parent × S_k) · h_k.
            let [pw, pv] = match self.tree.nodes[k].parent {
                Some(p) => self.velocity[p],
                None => [Vector3::zeros(); 2],
            };
            let [sw, sv] = self.subspace[k];
            let (cw, cv) = (pw.cross(&sw), pw.cross(&sv) + pv.cross(&sw));
            let [hn, hf] = self.momentum[k];
            let vav = 2.0 * (cw.dot(&hn) + cv.dot(&hf));
            grad[c.coord] -= c.scale * vav;
        }
        // 2 (∂S_k a)·(A v) where S depends on q_k: the heading, castor and steering angles.
        let heading = model.heading_index();
        for k in std::iter::once(heading).chain(model.castor_index()..model.n()) {
            self.unit.fill(0.0);
            self.unit[k] = 1.0;
            model.s_dot_u_into(q, &self.a, &self.unit, &self.sigma, &mut self.ds);
            let d: f64 = self.ds.iter().zip(&self.av).map(|(x, y)| x * y).sum();
            grad[k] -= 2.0 * d;
        }
        // 2 aᵀ ∂J̄_kᵀ n, over the coordinates J̄ depends on.
        let nm = model.n_arm();
        for k in (0..nm)
            .chain([heading])
            .chain(model.steer_index()..model.n())
        {
            model.jbar_derivative_into(frames, s, q, k, &mut self.dj);
            let mut x = 0.0;
            for c in 0..nmob {
                x += self.a[c] * (0..3).map(|r| self.dj[(r, c)] * n[r]).sum::<f64>();
            }
            grad[k] += 2.0 * x;
        }
        rho
    }

    /// World frames, motion subspaces, velocities (of the rates v) and composite momenta of
    /// the tree's nodes.
    fn world_pass(&mut self, _model: &Wmm, q: &[f64]) {
        let nt = self.tree.len();
        for i in 0..nt {
            let node = &self.tree.nodes[i];
            let c = self.tree.coupling[i];
            let qi = c.scale * q[c.coord] + c.offset;
            let motion = match node.joint {
                TreeJoint::Revolute { axis } => Isometry3::from_parts(
                    nalgebra::Translation3::identity(),
                    nalgebra::UnitQuaternion::from_scaled_axis(axis * qi),
                ),
                TreeJoint::Prismatic { axis } => {
                    Isometry3::from_parts((axis * qi).into(), nalgebra::UnitQuaternion::identity())
                }
            };
            let local = node.placement * motion;
            let f = match node.parent {
                Some(p) => self.frames[p] * local,
                None => local,
            };
            self.frames[i] = f;
            let o = f.translation.vector;
            self.subspace[i] = match node.joint {
                TreeJoint::Revolute { axis } => {
                    let z = f.rotation * axis;
                    [z, o.cross(&z)]
                }
                TreeJoint::Prismatic { axis } => [Vector3::zeros(), f.rotation * axis],
            };
            let rate = c.scale * self.v[c.coord];
            let [sw, sv] = self.subspace[i];
            let [pw, pv] = match node.parent {
                Some(p) => self.velocity[p],
                None => [Vector3::zeros(); 2],
            };
            self.velocity[i] = [pw + sw * rate, pv + sv * rate];
            // The body's momentum in the world: its inertia about the world origin.
            let inertia =
                Composite::of(&node.body).in_parent(f.rotation.to_rotation_matrix().matrix(), &o);
            let [w, v] = self.velocity[i];
            let (hn, hf) = inertia.apply(&w, &v);
            self.momentum[i] = [hn, hf];
        }
        // Composite momenta: children into parents (parents come first).
        for i in (0..nt).rev() {
            if let Some(p) = self.tree.nodes[i].parent {
                let [hn, hf] = self.momentum[i];
                self.momentum[p][0] += hn;
                self.momentum[p][1] += hf;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arm() -> (Wmm, Tree) {
        let src = include_str!("../../../examples/robots/unicycle_castor_6r.ron");
        let m = crate::files::robot::load(src).expect("valid");
        let t = Tree::arm(&m);
        (m, t)
    }

    fn robot(file: &str) -> Wmm {
        let path = format!("{}/../examples/robots/{file}", env!("CARGO_MANIFEST_DIR"));
        crate::files::robot::load(&std::fs::read_to_string(path).expect("readable")).expect("valid")
    }

    const ROBOTS: [&str; 6] = [
        "unicycle_2r.ron",
        "unicycle_castor_6r.ron",
        "omni_mecanum_2r.ron",
        "tricycle_2_1_2r.ron",
        "car_like_2r.ron",
        "two_steer_1_2_2r.ron",
    ];

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    #[test]
    fn impact_criterion_and_its_gradient_match_r_and_finite_differences() {
        let mut seed = 17;
        for file in ROBOTS {
            let m = robot(file);
            let mut iw = ImpactWorkspace::new(&m);
            let mut frames = vec![Isometry3::identity(); m.n_frames()];
            let mut worst: f64 = 0.0;
            for _ in 0..15 {
                let q: Vec<f64> = (0..m.n()).map(|_| lcg(&mut seed)).collect();
                let n =
                    Vector3::new(lcg(&mut seed), lcg(&mut seed), 0.5 * lcg(&mut seed)).normalize();
                let mut rho_at = |q: &[f64], grad: Option<&mut [f64]>| {
                    m.frames(q, &mut frames);
                    let s = m.s(q);
                    iw.evaluate(&m, &frames, &s, q, &n, grad)
                };
                let mut g = vec![0.0; m.n()];
                let rho = rho_at(&q, Some(&mut g));
                // ρ = nᵀ R n with R from the reference implementation.
                let a_bar = reduced(&m, &Tree::whole(&m), &q, &vec![0.0; m.ndof()]).a_bar;
                let r = operational_inverse_inertia(&m, &q, &a_bar);
                assert!((rho - n.dot(&(r * n))).abs() <= 1e-12 * rho.abs().max(1e-9));
                assert!(
                    g.iter().filter(|x| x.abs() > 1e-3 * rho).count() >= 2,
                    "{g:?}"
                );
                // Central differences over every coordinate of q.
                let h = 1e-6;
                for k in 0..m.n() {
                    let (mut a, mut b) = (q.clone(), q.clone());
                    a[k] += h;
                    b[k] -= h;
                    let num = (rho_at(&a, None) - rho_at(&b, None)) / (2.0 * h);
                    let scale = g.iter().fold(rho.abs(), |s, x| s.max(x.abs()));
                    worst = worst.max((g[k] - num).abs() / scale);
                    assert!(
                        (g[k] - num).abs() <= 1e-6 * scale,
                        "{file}: ∂ρ/∂q_{k} = {} vs {num}",
                        g[k]
                    );
                }
            }
            assert!(worst < 1e-6, "{file}: {worst}");
        }
    }

    #[test]
    fn point_bias_acceleration_is_jbar_dot_u() {
        // The tool point's acceleration at u̇ = 0 from the RNEA pass against the analytic
        // Σ_k ∂J̄/∂q_k q̇_k u and against central differences of J̄(q) u along q̇ = S u.
        let mut seed = 5;
        for file in ROBOTS {
            let m = robot(file);
            let tree = Tree::whole(&m);
            let mut dw = DynWorkspace::new(&m, &tree);
            let node = tree.index_of(m.n_arm() - 1);
            let point = m.arm.tool.translation.vector;
            for _ in 0..10 {
                let q: Vec<f64> = (0..m.n()).map(|_| lcg(&mut seed)).collect();
                let u: Vec<f64> = (0..m.ndof()).map(|_| lcg(&mut seed)).collect();
                dw.reduced(&m, &tree, &q, &u);
                let got = dw.point_bias_acceleration(&tree, node, &point);
                let s = m.s(&q);
                let qd = &s * nalgebra::DVector::from_column_slice(&u);
                // Steering inputs do not move the tool: J̄ has the mobility columns only.
                let uv = nalgebra::DVector::from_column_slice(&u[..m.n_arm() + m.delta_mob()]);
                let mut analytic = nalgebra::DVector::zeros(6);
                for k in 0..m.n() {
                    analytic += m.jbar_derivative(&q, k) * &uv * qd[k];
                }
                let h = 1e-6;
                let at = |sign: f64| {
                    let qh: Vec<f64> = q
                        .iter()
                        .zip(qd.iter())
                        .map(|(a, d)| a + sign * h * d)
                        .collect();
                    m.op_jbar(&qh, crate::model::Operational::Position) * &uv
                };
                let numeric = (at(1.0) - at(-1.0)) / (2.0 * h);
                let scale = numeric.rows(0, 3).norm().max(1e-3);
                for i in 0..3 {
                    assert!(
                        (got[i] - analytic[i]).abs() <= 1e-10 * scale,
                        "{file}: {got} vs analytic {analytic} numeric {numeric}"
                    );
                    assert!(
                        (got[i] - numeric[i]).abs() <= 1e-6 * scale,
                        "{file}: {got} vs differences {numeric}"
                    );
                }
            }
        }
    }

    #[test]
    fn s_dot_u_matches_finite_differences_of_s() {
        let mut seed = 5;
        for file in ROBOTS {
            let m = robot(file);
            for _ in 0..20 {
                let q: Vec<f64> = (0..m.n()).map(|_| 2.0 * lcg(&mut seed)).collect();
                let u: Vec<f64> = (0..m.ndof()).map(|_| lcg(&mut seed)).collect();
                let uv = nalgebra::DVector::from_column_slice(&u);
                let qd = m.s(&q) * &uv;
                let h = 1e-6;
                let at = |t: f64| -> Vec<f64> {
                    q.iter().zip(qd.iter()).map(|(a, b)| a + t * b).collect()
                };
                let fd = (m.s(&at(h)) - m.s(&at(-h))) * &uv / (2.0 * h);
                let an = m.s_dot_u(&q, &u);
                assert!(
                    (&fd - &an).amax() < 1e-7 * an.amax().max(1.0),
                    "{file}: {fd} vs {an}"
                );
            }
        }
    }

    #[test]
    fn armature_is_on_the_arm_joints_diagonal_of_a_and_its_torque_in_the_inverse_dynamics() {
        // unicycle_castor_6r's drives reflect 0.02 kg·m² each; against the same robot
        // without: Ā differs by exactly that on the arm's diagonal, C̄u and ḡ not at all, and
        // the RNEA by armature · q̈ on the arm's coordinates only.
        let geared = robot("unicycle_castor_6r.ron");
        let mut direct = geared.clone();
        direct.arm.joints.iter_mut().for_each(|j| j.armature = 0.0);
        assert!(geared.arm.joints.iter().all(|j| j.armature == 0.02));
        let (tg, td) = (Tree::whole(&geared), Tree::whole(&direct));
        let (nm, ndof) = (geared.n_arm(), geared.ndof());
        let mut seed = 5;
        for _ in 0..10 {
            let q: Vec<f64> = (0..geared.n()).map(|_| 2.0 * lcg(&mut seed)).collect();
            let u: Vec<f64> = (0..ndof).map(|_| lcg(&mut seed)).collect();
            let (rg, rd) = (reduced(&geared, &tg, &q, &u), reduced(&direct, &td, &q, &u));
            for r in 0..ndof {
                for c in 0..ndof {
                    let extra = if r == c && r < nm { 0.02 } else { 0.0 };
                    assert!((rg.a_bar[(r, c)] - rd.a_bar[(r, c)] - extra).abs() < 1e-12);
                }
            }
            assert!((&rg.c_bar_u - &rd.c_bar_u).amax() < 1e-12);
            assert!((&rg.g_bar - &rd.g_bar).amax() < 1e-12);
            let qd: Vec<f64> = (0..geared.n()).map(|_| lcg(&mut seed)).collect();
            let qdd: Vec<f64> = (0..geared.n()).map(|_| lcg(&mut seed)).collect();
            let (a, b) = (tg.rnea_q(&q, &qd, &qdd), td.rnea_q(&q, &qd, &qdd));
            for k in 0..geared.n() {
                let extra = if k < nm { 0.02 * qdd[k] } else { 0.0 };
                assert!((a[k] - b[k] - extra).abs() < 1e-12, "coordinate {k}");
            }
        }
    }

    #[test]
    fn reduced_inertia_is_spd_and_its_arm_block_is_the_fixed_base_arm() {
        let mut seed = 9;
        for file in ROBOTS {
            let m = robot(file);
            let whole = Tree::whole(&m);
            let arm = Tree::arm(&m);
            for _ in 0..20 {
                let q: Vec<f64> = (0..m.n()).map(|_| 2.0 * lcg(&mut seed)).collect();
                let u = vec![0.0; m.ndof()];
                let r = reduced(&m, &whole, &q, &u);
                assert!((&r.a_bar - r.a_bar.transpose()).amax() < 1e-12, "{file}");
                assert!(
                    r.a_bar.clone().cholesky().is_some(),
                    "{file}: Ā not positive definite"
                );
                let am = arm.crba(&q[..m.n_arm()]);
                assert!((r.a_m(&m) - &am).amax() < 1e-12, "{file}: arm block of Ā");
                // The blocks tile Ā: [A_m, Ā_p/m ; Ā_p/mᵀ, Ā_p + Ā_mp].
                let (nm, dm) = (m.n_arm(), m.delta_man());
                assert_eq!(r.a_pm(&m), r.a_bar.view((0, nm), (nm, dm)).into_owned());
                let lower = r.a_bar.view((nm, 0), (dm, nm)).into_owned();
                assert!((r.a_pm(&m).transpose() - lower).amax() < 1e-12);
                assert!(
                    r.a_p(&m).clone().cholesky().is_some(),
                    "{file}: platform block SPD"
                );
                // At rest the velocity terms vanish.
                assert!(r.c_bar_u.amax() < 1e-12);
            }
        }
    }

    #[test]
    fn kinetic_energy_is_conserved_without_actuation_or_gravity() {
        for file in [
            "unicycle_2r.ron",
            "unicycle_castor_6r.ron",
            "car_like_2r.ron",
        ] {
            let m = robot(file);
            let mut tree = Tree::whole(&m);
            tree.gravity = Vector3::zeros();
            let mut q = m.home.clone();
            let mut u: Vec<f64> = (0..m.ndof())
                .map(|k| 0.4 * ((k as f64) * 1.3).sin() + 0.1)
                .collect();
            let energy = |q: &[f64], u: &[f64]| {
                let r = reduced(&m, &tree, q, u);
                let uv = nalgebra::DVector::from_column_slice(u);
                0.5 * uv.dot(&(&r.a_bar * &uv))
            };
            // ẋ = (q̇, u̇) = (S u, −Ā⁻¹ C̄u), RK4.
            let f = |q: &[f64], u: &[f64]| -> (Vec<f64>, Vec<f64>) {
                let r = reduced(&m, &tree, q, u);
                let qd = m.s(q) * nalgebra::DVector::from_column_slice(u);
                let ud = r.a_bar.cholesky().expect("spd").solve(&(-&r.c_bar_u));
                (qd.as_slice().to_vec(), ud.as_slice().to_vec())
            };
            let e0 = energy(&q, &u);
            let dt = 2e-3;
            let axpy = |x: &[f64], k: &[f64], h: f64| -> Vec<f64> {
                x.iter().zip(k).map(|(a, b)| a + h * b).collect()
            };
            for _ in 0..(10.0 / dt) as usize {
                let (k1q, k1u) = f(&q, &u);
                let (k2q, k2u) = f(&axpy(&q, &k1q, dt / 2.0), &axpy(&u, &k1u, dt / 2.0));
                let (k3q, k3u) = f(&axpy(&q, &k2q, dt / 2.0), &axpy(&u, &k2u, dt / 2.0));
                let (k4q, k4u) = f(&axpy(&q, &k3q, dt), &axpy(&u, &k3u, dt));
                for i in 0..q.len() {
                    q[i] += dt / 6.0 * (k1q[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i]);
                }
                for i in 0..u.len() {
                    u[i] += dt / 6.0 * (k1u[i] + 2.0 * k2u[i] + 2.0 * k3u[i] + k4u[i]);
                }
            }
            let e1 = energy(&q, &u);
            assert!(((e1 - e0) / e0).abs() < 1e-6, "{file}: energy {e0} -> {e1}");
        }
    }

    #[test]
    fn computed_torque_realises_the_motion_and_the_wheels_take_the_rest() {
        use nalgebra::DVector;
        let mut seed = 21;
        for file in ROBOTS {
            let m = robot(file);
            let tree = Tree::whole(&m);
            let mbar = m.s(&m.home).transpose() * actuation_matrix(&m);
            for _ in 0..10 {
                let q: Vec<f64> = (0..m.n()).map(|_| 2.0 * lcg(&mut seed)).collect();
                let u: Vec<f64> = (0..m.ndof()).map(|_| lcg(&mut seed)).collect();
                let ud: Vec<f64> = (0..m.ndof()).map(|_| lcg(&mut seed)).collect();
                let r = reduced(&m, &tree, &q, &u);
                let rhs = &r.a_bar * DVector::from_column_slice(&ud) + &r.c_bar_u + &r.g_bar;
                let mbar = m.s(&q).transpose() * actuation_matrix(&m);
                let gamma = match computed_torque(&mbar, &rhs) {
                    Ok(g) => g,
                    Err(e) => panic!("{file}: {e}"),
                };
                assert!(
                    (&mbar * &gamma - &rhs).amax() < 1e-9 * rhs.amax().max(1.0),
                    "{file}"
                );
                // Eq. (25) holds with the reactions λ: A q̈ + C q̇ + g − MΓ = Dᵀλ.
                let zero = DVector::zeros(m.n());
                let lambda = wheel_reactions(&m, &tree, &q, &u, &ud, gamma.as_slice(), &zero);
                let s = m.s(&q);
                let qd = &s * DVector::from_column_slice(&u);
                let qdd = &s * DVector::from_column_slice(&ud) + m.s_dot_u(&q, &u);
                let tau = DVector::from_vec(tree.rnea_q(&q, qd.as_slice(), qdd.as_slice()));
                let residual = tau - actuation_matrix(&m) * &gamma - m.d(&q).transpose() * &lambda;
                assert!(
                    residual.amax() < 1e-8 * rhs.amax().max(1.0),
                    "{file}: residual {}",
                    residual.amax()
                );
            }
            let _ = mbar;
        }
        // With every wheel passive, the platform inputs cannot be produced.
        let mut m = robot("unicycle_2r.ron");
        m.wheels.iter_mut().for_each(|w| w.actuated = false);
        let mbar = m.s(&m.home).transpose() * actuation_matrix(&m);
        let rhs = nalgebra::DVector::from_element(m.ndof(), 1.0);
        assert_eq!(
            computed_torque(&mbar, &rhs),
            Err(Underactuated { rank: 2, ndof: 4 })
        );
    }

    #[test]
    fn contact_term_does_the_virtual_work_of_the_force() {
        use nalgebra::DVector;
        let m = robot("car_like_2r.ron");
        let mut seed = 3;
        for _ in 0..10 {
            let q: Vec<f64> = (0..m.n()).map(|_| lcg(&mut seed)).collect();
            let u = DVector::from_fn(m.ndof(), |_, _| lcg(&mut seed));
            let f = Vector3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) * 10.0;
            // Power: (B̄ᵀf) · u = f · (velocity of the tool point), the velocity from J S u.
            let qd = m.s(&q) * &u;
            let v = m.op_jacobian(&q, crate::model::Operational::Position) * qd;
            let lhs = contact_term(&m, &q, &f).dot(&u);
            assert!((lhs - f.dot(&Vector3::new(v[0], v[1], v[2]))).abs() < 1e-12);
        }
        assert_eq!(mbar(&m, &m.home).shape(), (m.ndof(), actuators(&m).len()));
    }

    #[test]
    fn null_space_torques_do_not_accelerate_the_end_effector() {
        let m = robot("unicycle_castor_6r.ron");
        let tree = Tree::whole(&m);
        let q = m.home.clone();
        let r = reduced(&m, &tree, &q, &vec![0.0; m.ndof()]);
        let bbar = m.bbar(&q, crate::model::Operational::Position);
        let n = torque_null_projector(&r.a_bar, &bbar);
        let ainv = r.a_bar.clone().try_inverse().expect("invertible");
        assert!((&bbar * &ainv * &n).amax() < 1e-10);
        assert!((&n * &n - &n).amax() < 1e-10);
        // R = J̄ Ā⁻¹ J̄ᵀ, symmetric positive definite, and the impact force it gives.
        let rr = operational_inverse_inertia(&m, &q, &r.a_bar);
        assert!((rr - rr.transpose()).amax() < 1e-12);
        assert!(rr.cholesky().is_some());
        let nrm = Vector3::new(1.0, 0.0, 0.0);
        let v = Vector3::new(0.2, 0.05, 0.0);
        let f = impact_force(&rr, &v, &nrm, 0.5);
        assert!((f - 1.5 * 0.2 / rr[(0, 0)]).abs() < 1e-12);
        assert!(f > 0.0);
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
