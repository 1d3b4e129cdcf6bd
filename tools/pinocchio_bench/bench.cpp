// Times Pinocchio's CRBA + RNEA (C++, the library behind `pip install pin`) for the 6R arm of
// examples/robots/unicycle_castor_6r.ron (its numbers copied below: mount, modified DH, link
// inertials), and with argument `whole` for that whole robot as the same tree wmm's
// Tree::whole builds (n = 13), to compare with `cargo bench -p wmm-runtime --bench dynamics`.
// Build and run with tools/pinocchio_bench/run.sh [whole]. Prints the median over batches.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <string>
#include <vector>

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>

using pinocchio::SE3;

static SE3 mdh(double alpha, double a, double theta, double d) {
  SE3 rx(Eigen::AngleAxisd(alpha, Eigen::Vector3d::UnitX()).toRotationMatrix(), Eigen::Vector3d::Zero());
  SE3 tx(Eigen::Matrix3d::Identity(), Eigen::Vector3d(a, 0, 0));
  SE3 rz(Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()).toRotationMatrix(), Eigen::Vector3d::Zero());
  SE3 tz(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, d));
  return rx * tx * rz * tz;
}

int main(int argc, char** argv) {
  // unicycle_castor_6r.ron: alpha, a, theta, d, mass, com, inertia diagonal.
  const double pi2 = 1.5707963267948966;
  const double arm[6][10] = {
      {0.0, 0.0, 0.0, 0.2, 3.0, 0.0, 0.0, -0.05, 0.02, 0.02},
      {-pi2, 0.0, 0.0, 0.0, 4.0, 0.2, 0.0, 0.0, 0.01, 0.06},
      {0.0, 0.4, 0.0, 0.0, 2.5, 0.02, 0.0, 0.15, 0.03, 0.03},
      {-pi2, 0.05, 0.0, 0.35, 1.2, 0.0, 0.0, -0.05, 0.004, 0.004},
      {pi2, 0.0, 0.0, 0.0, 0.8, 0.0, 0.0, 0.0, 0.001, 0.001},
      {-pi2, 0.0, 0.0, 0.0, 0.4, 0.0, 0.0, 0.03, 0.0005, 0.0005},
  };
  const double izz[6] = {0.01, 0.06, 0.005, 0.002, 0.001, 0.0003};
  const bool whole = argc > 1 && std::string(argv[1]) == "whole";
  pinocchio::Model model;
  model.name = whole ? "whole robot (x, y, theta, 2 wheels, castor steer + spin, 6R arm)" : "6R arm";
  SE3 place = SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.15, 0.0, 0.45));
  pinocchio::JointIndex parent = 0;
  if (whole) {
    // The platform on x, y, theta joints; wheels as in Tree::whole (wmm's dynamics.rs).
    auto px = model.addJoint(0, pinocchio::JointModelPX(), SE3::Identity(), "x");
    auto py = model.addJoint(px, pinocchio::JointModelPY(), SE3::Identity(), "y");
    auto rz = model.addJoint(py, pinocchio::JointModelRZ(), SE3::Identity(), "theta");
    model.appendBodyToJoint(rz, pinocchio::Inertia(40.0, Eigen::Vector3d(0, 0, 0.15),
                                                   Eigen::Vector3d(1.1, 1.4, 2.0).asDiagonal()));
    const double wheels[2][2] = {{pi2, 0.0}, {-pi2, 2 * pi2}};
    for (int k = 0; k < 2; ++k) {
      double a = wheels[k][0], ab = wheels[k][0] + wheels[k][1];
      Eigen::Vector3d axle(std::cos(ab), std::sin(ab), 0.0);
      auto j = model.addJoint(rz, pinocchio::JointModelRevoluteUnaligned(axle),
                              SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.25 * std::cos(a), 0.25 * std::sin(a), 0.1)),
                              "wheel" + std::to_string(k));
      model.appendBodyToJoint(j, pinocchio::Inertia(0.0, Eigen::Vector3d::Zero(), 0.02 * axle * axle.transpose()));
    }
    // Castor: steering axis at (l, alpha) = (0.35, pi), trailing d = 0.05, r = 0.05.
    double ca = std::cos(2 * pi2), sa = std::sin(2 * pi2);
    auto steer = model.addJoint(rz, pinocchio::JointModelRZ(),
                                SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.35 * ca, 0.35 * sa, 0.05)), "castor_steer");
    model.appendBodyToJoint(steer, pinocchio::Inertia(0.0, Eigen::Vector3d::Zero(), 0.001 * Eigen::Vector3d::UnitZ() * Eigen::Vector3d::UnitZ().transpose()));
    Eigen::Vector3d axle(ca, sa, 0.0);
    auto spin = model.addJoint(steer, pinocchio::JointModelRevoluteUnaligned(axle),
                               SE3(Eigen::Matrix3d::Identity(), 0.05 * Eigen::Vector3d(sa, -ca, 0.0)), "castor_spin");
    model.appendBodyToJoint(spin, pinocchio::Inertia(0.0, Eigen::Vector3d::Zero(), 0.002 * axle * axle.transpose()));
    parent = rz;
  }
  for (int k = 0; k < 6; ++k) {
    const double* r = arm[k];
    parent = model.addJoint(parent, pinocchio::JointModelRZ(), place * mdh(r[0], r[1], r[2], r[3]),
                            "j" + std::to_string(k + 1));
    Eigen::Matrix3d inertia = Eigen::Vector3d(r[8], r[9], izz[k]).asDiagonal();
    model.appendBodyToJoint(parent, pinocchio::Inertia(r[4], Eigen::Vector3d(r[5], r[6], r[7]), inertia));
    place = SE3::Identity();
  }
  pinocchio::Data data(model);
  Eigen::VectorXd q = Eigen::VectorXd::Constant(model.nq, 0.3);
  Eigen::VectorXd v = Eigen::VectorXd::Constant(model.nv, 0.2);
  Eigen::VectorXd a = Eigen::VectorXd::Zero(model.nv);
  const int batch = 20000;
  std::vector<double> per_call;
  double sink = 0;
  for (int b = 0; b < 60; ++b) {
    auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < batch; ++i) {
      q[0] += 1e-9;
      pinocchio::crba(model, data, q);
      pinocchio::rnea(model, data, q, v, a);
      sink += data.M(0, 0) + data.tau[0];
    }
    auto t1 = std::chrono::steady_clock::now();
    per_call.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / batch);
  }
  std::sort(per_call.begin(), per_call.end());
  std::printf("pinocchio crba+rnea, %s (nv = %d): median %.1f ns (min %.1f, max %.1f) [%g]\n",
              model.name.c_str(), model.nv, per_call[per_call.size() / 2], per_call.front(),
              per_call.back(), sink > 0 ? 0.0 : 1.0);
  return 0;
}
