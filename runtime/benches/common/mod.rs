//! The robot and configuration both benchmarks measure: `unicycle_castor_6r` (n = 13,
//! ndof = 8) at its home configuration, heading 0.4 rad, castor at 0.3 rad.

use wmm_runtime::Wmm;

pub fn robot_6r() -> (Wmm, Vec<f64>) {
    let path = format!(
        "{}/../examples/robots/unicycle_castor_6r.ron",
        env!("CARGO_MANIFEST_DIR")
    );
    let model = wmm_runtime::files::robot::load(&std::fs::read_to_string(path).expect("readable"))
        .expect("valid");
    let mut q = model.home.clone();
    q[model.heading_index()] = 0.4;
    q[model.castor_index()] = 0.3;
    (model, q)
}

/// One full kinematic control tick of the 6R example: model (FK, J, S, J̄, J̄⋆, N), every
/// constraint's indicator and the arbitration, the active potential's gradient, the
/// redundancy term, the actuator-limit scaling (α_s) and the operational command.
#[allow(dead_code)] // each bench or test uses part of the fixture
pub struct ControlTick {
    pub model: Wmm,
    pub q: Vec<f64>,
    pub mission: wmm_lang::ir::Mission,
    pub ws: wmm_runtime::model::kin::Workspace,
    pub core: wmm_runtime::control::reactive::Core,
    pub obstacles: wmm_runtime::control::reactive::Obstacles,
    pub scene: wmm_runtime::files::scene::Scene,
    pub u: Vec<f64>,
    pub torque: wmm_runtime::control::torque::TorqueWorkspace,
    pub gamma: Vec<f64>,
    pub grad: Vec<f64>,
    pub u_meas: Vec<f64>,
    pub safety: wmm_runtime::control::safety::Safety,
    pub accel: Vec<f64>,
    /// The ticks at which the safety layer acted.
    pub acted: usize,
    /// The steering rates' state (steerable wheels: `control::steering`).
    pub steering: wmm_runtime::control::steering::Steering,
}

/// Five obstacles around the 6R robot's home: the fixture's one (near the platform, the
/// active constraint), two within the arm's reach, two farther off.
#[allow(dead_code)] // the control bench and the no-alloc test use it
pub const FIVE_OBSTACLES: &str = "Scene(obstacles: [
    Obstacle(name: \"o\", position: (0.6, 0.45), radius: 0.1),
    Obstacle(name: \"a\", position: (0.9, -0.35), radius: 0.1, height: 0.4),
    Obstacle(name: \"b\", position: (-0.7, 0.5), radius: 0.15),
    Obstacle(name: \"c\", position: (2.0, 1.5), radius: 0.2),
    Obstacle(name: \"d\", position: (-1.5, -1.2), radius: 0.2),
])";

#[allow(dead_code)]
impl ControlTick {
    /// Three constraints (an obstacle near the platform, the joint limits, the manipulability
    /// as default), planar operational coordinates, the obstacle known.
    pub fn new() -> Self {
        Self::in_space(wmm_runtime::model::Operational::Planar)
    }

    /// [`ControlTick::new`] in the operational space `op`.
    pub fn in_space(op: wmm_runtime::model::Operational) -> Self {
        Self::in_scene(
            op,
            "Scene(obstacles: [Obstacle(name: \"o\", position: (0.6, 0.45), radius: 0.1)])",
        )
    }

    /// [`ControlTick::in_space`] among the obstacles of `scene` (RON), every one known.
    pub fn in_scene(op: wmm_runtime::model::Operational, scene: &str) -> Self {
        let (model, q) = robot_6r();
        Self::on(model, q, op, scene)
    }

    /// The car-like platform with its 2R arm (`car_like_2r.ron`: a steered front wheel, three
    /// driven wheels for one degree of mobility), planar, at a turned heading and steering
    /// angle, the obstacle of [`ControlTick::new`].
    pub fn car_like() -> Self {
        let path = format!(
            "{}/../examples/robots/car_like_2r.ron",
            env!("CARGO_MANIFEST_DIR")
        );
        let model =
            wmm_runtime::files::robot::load(&std::fs::read_to_string(path).expect("readable"))
                .expect("valid");
        let mut q = model.home.clone();
        q[model.heading_index()] = 0.4;
        q[model.steer_index()] = 0.3;
        Self::on(
            model,
            q,
            wmm_runtime::model::Operational::Planar,
            "Scene(obstacles: [Obstacle(name: \"o\", position: (0.6, 0.45), radius: 0.1)])",
        )
    }

    /// The fixture of `model` at `q` in the operational space `op` among `scene`'s obstacles.
    pub fn on(model: Wmm, q: Vec<f64>, op: wmm_runtime::model::Operational, scene: &str) -> Self {
        Self::with_default(
            model,
            q,
            op,
            scene,
            "constraint dexterity = manipulability default",
        )
    }

    /// [`ControlTick::new`] with the tip-over potential as the default constraint in place of
    /// the manipulability, the tool carrying 5 kg (the obstacle not known yet: it is active).
    pub fn tip_over() -> Self {
        let (model, q) = robot_6r();
        let mut f = Self::with_default(
            model,
            q,
            wmm_runtime::model::Operational::Planar,
            "Scene(obstacles: [Obstacle(name: \"o\", position: (0.6, 0.45), radius: 0.1)])",
            "constraint stable = tip_over default",
        );
        f.obstacles.known.fill(false);
        f.core.set_payload(Some(&wmm_runtime::model::Body {
            mass: 5.0,
            com: nalgebra::Vector3::zeros(),
            inertia: nalgebra::Matrix3::zeros(),
        }));
        f
    }

    /// [`ControlTick::on`] with `default` (a constraint's declaration) beside the obstacle and
    /// the joint limits.
    pub fn with_default(
        model: Wmm,
        q: Vec<f64>,
        op: wmm_runtime::model::Operational,
        scene: &str,
        default: &str,
    ) -> Self {
        let target = match op.dim() {
            2 => "(1 m, 0.5 m)",
            3 => "(1 m, 0.5 m, 0.6 m)",
            4 => "(1 m, 0.5 m, 0.6 m, 30 deg)",
            _ => "(1 m, 0.5 m, 0.6 m, 180 deg, 0 deg, 30 deg)",
        };
        let c = wmm_lang::compile(&format!(
            "mission \"bench\" {{ robot \"r\" scene \"s\" period 10 ms operational {}
               constraint avoid = obstacle_distance(platform) {{
                   activate when distance < 0.6 m release when distance > 0.8 m }}
               constraint limits = joint_limits {{
                   activate when margin < 10 deg release when margin > 20 deg }}
               {default}
               blend 0.4 s
               task a {{ move to {target} trapezoid(vmax 0.2 m/s, amax 0.2 m/s2)
                        on done -> z }}
               final z }}",
            op.name()
        ));
        let mission = c.mission.expect("the bench mission compiles");
        let scene = wmm_runtime::files::scene::load(scene).expect("valid scene");
        let mut obstacles = wmm_runtime::control::reactive::Obstacles::new(Some(&scene));
        obstacles.known.fill(true);
        let ws = wmm_runtime::model::kin::Workspace::new(
            &model,
            op,
            wmm_runtime::model::kin::Weighting::Identity,
        )
        .expect("weights");
        let core =
            wmm_runtime::control::reactive::Core::new(&mission, &model, &ws).expect("joints");
        let u = vec![0.0; model.ndof()];
        let torque =
            wmm_runtime::control::torque::TorqueWorkspace::new(&model, op.dim()).expect("actuated");
        let u_meas = (0..model.ndof()).map(|k| 0.05 * k as f64 - 0.1).collect();
        let gamma = vec![0.0; torque.n_actuators()];
        ControlTick {
            steering: wmm_runtime::control::steering::Steering::new(&model),
            safety: wmm_runtime::control::safety::Safety::new(&model, &q, op.dim()),
            accel: vec![0.0; model.ndof()],
            acted: 0,
            torque,
            gamma,
            grad: vec![0.0; ws.jbar.ncols()],
            u_meas,
            model,
            q,
            mission,
            ws,
            core,
            obstacles,
            scene,
            u,
        }
    }

    /// A set-point 1 cm ahead of the tool and turned by 0.01 rad about z, moving at
    /// (0.2, 0.05) m/s and 0.1 rad/s about z, accelerating at `a` (m/s², in the plane).
    fn setpoint(
        &self,
        tool: &nalgebra::Isometry3<f64>,
        a: [f64; 2],
    ) -> wmm_runtime::control::setpoint::Setpoint {
        let mut sp = wmm_runtime::control::setpoint::Setpoint::at_rest(tool);
        sp.p[0] += 0.01;
        sp.r = nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::z_axis(), 0.01) * sp.r;
        sp.v = [0.2, 0.05, 0.0, 0.0, 0.0, 0.1];
        sp.a[..2].copy_from_slice(&a);
        sp
    }

    /// The model at `q`, every indicator and the arbitration at time `t`.
    pub fn evaluate_and_arbitrate(&mut self, t: f64) {
        let wmm_lang::ir::StateKind::Task(task) = &self.mission.states[0].kind else {
            unreachable!("the first state is a task")
        };
        self.ws.evaluate(&self.model, &self.q);
        let env = wmm_runtime::control::reactive::Env {
            obstacles: &self.obstacles,
            scene: Some(&self.scene),
        };
        self.core.arbitrate(
            &wmm_runtime::control::reactive::Now {
                t,
                model: &self.model,
                ws: &self.ws,
                q: &self.q,
                env: &env,
            },
            task,
        );
    }

    /// One torque-control tick at time `t` (the robot moving at `u_meas`): model, indicators
    /// and arbitration, the potential's input gradient, the steering rates (steerable wheels:
    /// the wanted motion, the singular episodes), the reduced dynamics, computed torque
    /// with the dynamically consistent inverse, the torque null-space projection and α_s
    /// against the effort limits. Returns α_s.
    pub fn torque_tick(&mut self, t: f64) -> f64 {
        self.evaluate_and_arbitrate(t);
        let env = wmm_runtime::control::reactive::Env {
            obstacles: &self.obstacles,
            scene: Some(&self.scene),
        };
        self.core
            .input_gradient(&wmm_runtime::control::reactive::Now {
                t,
                model: &self.model,
                ws: &self.ws,
                q: &self.q,
                env: &env,
            });
        let nmob = self.model.n_arm() + self.model.delta_mob();
        let (_, reference) = self.core.redundancy_velocity(
            &wmm_runtime::control::reactive::Now {
                t,
                model: &self.model,
                ws: &self.ws,
                q: &self.q,
                env: &env,
            },
            &self.u_meas[..nmob],
        );
        self.grad.copy_from_slice(reference);
        let tool = self.ws.tool();
        let setpoint = self.setpoint(&tool, [0.1, 0.0]);
        // Steerable wheels: their rates, the steering rows of the task.
        let nmob = self.model.n_arm() + self.model.delta_mob();
        wmm_runtime::control::steering::steer(
            &mut self.steering,
            &self.core,
            &wmm_runtime::control::reactive::Now {
                t,
                model: &self.model,
                ws: &self.ws,
                q: &self.q,
                env: &env,
            },
            &setpoint,
            &self.u_meas[..nmob],
            &mut self.torque.zeta_ref,
        );
        self.torque
            .command(
                &self.model,
                &self.ws,
                &self.q,
                &self.u_meas,
                &setpoint,
                &tool,
                &wmm_runtime::control::torque::TorqueGains::default(),
                &self.grad,
                1.0,
                None,
                &mut self.gamma,
            )
            .expect("a regular configuration")
            .alpha
    }

    /// [`ControlTick::tick`] and the safety layer over its command; returns α_s.
    pub fn safe_tick(&mut self, t: f64) -> f64 {
        let alpha = self.tick(t);
        let env = wmm_runtime::control::reactive::Env {
            obstacles: &self.obstacles,
            scene: Some(&self.scene),
        };
        let now = wmm_runtime::control::reactive::Now {
            t,
            model: &self.model,
            ws: &self.ws,
            q: &self.q,
            env: &env,
        };
        if self
            .safety
            .limit_velocity(&now, 0.01, Some(&self.core.c_max), &mut self.u)
            .is_some()
        {
            self.acted += 1;
        }
        alpha
    }

    /// [`ControlTick::torque_tick`] and the safety layer over its accelerations.
    pub fn safe_torque_tick(&mut self, t: f64) -> f64 {
        let alpha = self.torque_tick(t);
        let env = wmm_runtime::control::reactive::Env {
            obstacles: &self.obstacles,
            scene: Some(&self.scene),
        };
        self.torque
            .accelerations(&self.ws, &self.gamma, &[0.0; 3], &mut self.accel);
        if self
            .safety
            .limit_acceleration(
                &wmm_runtime::control::reactive::Now {
                    t,
                    model: &self.model,
                    ws: &self.ws,
                    q: &self.q,
                    env: &env,
                },
                &self.u_meas,
                0.01,
                &mut self.accel,
            )
            .is_some()
        {
            self.acted += 1;
            self.torque
                .torques_for(&self.ws, &self.accel, &[0.0; 3], &mut self.gamma);
        }
        alpha
    }

    /// One tick at time `t`; returns α_s.
    pub fn tick(&mut self, t: f64) -> f64 {
        self.evaluate_and_arbitrate(t);
        let env = wmm_runtime::control::reactive::Env {
            obstacles: &self.obstacles,
            scene: Some(&self.scene),
        };
        let tool = self.ws.tool();
        let setpoint = self.setpoint(&tool, [0.0, 0.0]);
        wmm_runtime::control::kinematic::kinematic_command(
            &self.ws,
            &wmm_runtime::control::kinematic::Gains::default(),
            &setpoint,
            &tool,
            &mut self.u,
        );
        self.core
            .command(
                &wmm_runtime::control::reactive::Now {
                    t,
                    model: &self.model,
                    ws: &self.ws,
                    q: &self.q,
                    env: &env,
                },
                &mut self.u,
            )
            .alpha
    }
}
