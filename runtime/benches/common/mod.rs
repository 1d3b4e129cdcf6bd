//! The robot and configuration both benchmarks measure: `unicycle_castor_6r` (n = 13,
//! ndof = 8) at its home configuration, heading 0.4 rad, castor at 0.3 rad.

use wmm_runtime::Wmm;

pub fn robot_6r() -> (Wmm, Vec<f64>) {
    let path = format!(
        "{}/../examples/robots/unicycle_castor_6r.ron",
        env!("CARGO_MANIFEST_DIR")
    );
    let model =
        wmm_runtime::robot::load(&std::fs::read_to_string(path).expect("readable")).expect("valid");
    let mut q = model.home.clone();
    q[model.platform_index() + 2] = 0.4;
    q[model.castor_index()] = 0.3;
    (model, q)
}
