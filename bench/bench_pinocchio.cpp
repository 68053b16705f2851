// Per-call time of Pinocchio's rnea, crba and aba in C++ (headers of the pin wheel, Eigen from
// Debian), on the rigid arm described by pin_model.hpp (written by python -m codegen bench).
// Prints one JSON object: median ns per call over REPEATS timed loops.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>

#include "pin_model.hpp"

namespace {
volatile double sink;

template <class F>
double median_ns(F&& call, int repeats) {
  using clock = std::chrono::steady_clock;
  long calls = 1;
  for (;;) {
    auto t0 = clock::now();
    for (long k = 0; k < calls; k++) call(k);
    if (std::chrono::duration<double, std::nano>(clock::now() - t0).count() > 5e6 || calls > (1L << 26)) break;
    calls *= 2;
  }
  std::vector<double> t;
  for (int r = 0; r < repeats; r++) {
    auto t0 = clock::now();
    for (long k = 0; k < calls; k++) call(k);
    t.push_back(std::chrono::duration<double, std::nano>(clock::now() - t0).count() / double(calls));
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}
}  // namespace

int main(int argc, char** argv) {
  const int repeats = argc > 1 ? std::atoi(argv[1]) : 21;
  pinocchio::Model model;
  model.gravity.linear(Eigen::Vector3d(GRAVITY[0], GRAVITY[1], GRAVITY[2]));
  pinocchio::JointIndex parent = 0;
  for (int i = 0; i < N_JOINTS; i++) {
    Eigen::Matrix3d rot = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(PLACEMENT_R[i]);
    pinocchio::SE3 placement(rot, Eigen::Vector3d(PLACEMENT_P[i][0], PLACEMENT_P[i][1], PLACEMENT_P[i][2]));
    const std::string name = "j" + std::to_string(i);
    if (JOINT_TYPE[i] == 0)
      parent = model.addJoint(parent, pinocchio::JointModelRZ(), placement, name);
    else
      parent = model.addJoint(parent, pinocchio::JointModelPZ(), placement, name);
    Eigen::Matrix3d inertia = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(INERTIA[i]);
    model.appendBodyToJoint(parent, pinocchio::Inertia(MASS[i], Eigen::Vector3d(COM[i][0], COM[i][1], COM[i][2]),
                                                       inertia), pinocchio::SE3::Identity());
  }
  pinocchio::Data data(model);
  const int states = 64;
  std::vector<Eigen::VectorXd> q, v, a;
  for (int s = 0; s < states; s++) {
    q.push_back(Eigen::VectorXd::Random(N_JOINTS));
    v.push_back(Eigen::VectorXd::Random(N_JOINTS));
    a.push_back(Eigen::VectorXd::Random(N_JOINTS));
  }
  const double rnea = median_ns([&](long k) {
    sink = pinocchio::rnea(model, data, q[k % states], v[k % states], a[k % states])[0]; }, repeats);
  const double crba = median_ns([&](long k) { sink = pinocchio::crba(model, data, q[k % states])(0, 0); }, repeats);
  const double aba = median_ns([&](long k) {
    sink = pinocchio::aba(model, data, q[k % states], v[k % states], a[k % states])[0]; }, repeats);
  std::printf("{\"rnea\": %.3f, \"mass_matrix\": %.3f, \"forward_dynamics\": %.3f}\n", rnea, crba, aba);
  return 0;
}
