// Peer benchmark: Pinocchio's forward dynamics (aba) and its derivatives
// (computeABADerivatives) on the sprung conveyor of geometry/sprung-conveyor.json, at 64
// states, as maglev-dynamics/benches/derivatives.rs times ours (BENCHMARKS.md, "Derivatives").
//
// The tree: the carriage (56 kg and the benchmark's 25 kg load at (0, 0, 0.25) m) on a root
// joint, and four modules of 6 kg on prismatic joints along z at (+-0.5, +-0.5, -0.08) m. Two
// root joints: Pinocchio's own free flyer (quaternion, 7 + 6 coordinates) and a composite of
// three translations and the rotations z, y, x, the Cardan coordinates maglev uses. The joint
// springs and dampers are forces outside the tree for Pinocchio (they would enter tau), so
// they are left out on both sides' account: their derivatives are constants.
//
// Built and run by run.sh; prints ns per state for each algorithm and root joint.
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/aba-derivatives.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/multibody.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <vector>

namespace pin = pinocchio;

static pin::Model sprung_conveyor(bool free_flyer) {
  pin::Model model;
  pin::Inertia carriage(56.0, Eigen::Vector3d::Zero(), Eigen::Vector3d(7.75, 7.86, 14.39).asDiagonal());
  pin::Inertia load(25.0, Eigen::Vector3d(0.0, 0.0, 0.25),
                    Eigen::Vector3d(0.552, 1.151, 1.443).asDiagonal());
  pin::JointIndex root;
  if (free_flyer) {
    root = model.addJoint(0, pin::JointModelFreeFlyer(), pin::SE3::Identity(), "root");
  } else {
    pin::JointModelComposite cardan;
    cardan.addJoint(pin::JointModelPX());
    cardan.addJoint(pin::JointModelPY());
    cardan.addJoint(pin::JointModelPZ());
    cardan.addJoint(pin::JointModelRZ());
    cardan.addJoint(pin::JointModelRY());
    cardan.addJoint(pin::JointModelRX());
    root = model.addJoint(0, cardan, pin::SE3::Identity(), "root");
  }
  model.appendBodyToJoint(root, carriage + load, pin::SE3::Identity());
  const double corners[4][2] = {{0.5, 0.5}, {0.5, -0.5}, {-0.5, 0.5}, {-0.5, -0.5}};
  for (int k = 0; k < 4; ++k) {
    pin::SE3 at(Eigen::Matrix3d::Identity(), Eigen::Vector3d(corners[k][0], corners[k][1], -0.08));
    auto j = model.addJoint(root, pin::JointModelPZ(), at, "module" + std::to_string(k));
    model.appendBodyToJoint(
        j, pin::Inertia(6.0, Eigen::Vector3d::Zero(), Eigen::Vector3d(0.01, 0.05, 0.05).asDiagonal()),
        pin::SE3::Identity());
  }
  return model;
}

int main(int argc, char** argv) {
  double seconds = 1.0;
  int runs = 5;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--seconds")) seconds = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--runs")) runs = std::atoi(argv[i + 1]);
  }
  for (bool free_flyer : {true, false}) {
    pin::Model model = sprung_conveyor(free_flyer);
    pin::Data data(model);
    const int states = 64;
    std::srand(1);
    std::vector<Eigen::VectorXd> q, v, tau;
    for (int s = 0; s < states; ++s) {
      q.push_back(pin::randomConfiguration(model, -0.3 * Eigen::VectorXd::Ones(model.nq),
                                           0.3 * Eigen::VectorXd::Ones(model.nq)));
      v.push_back(Eigen::VectorXd::Random(model.nv));
      tau.push_back(100.0 * Eigen::VectorXd::Random(model.nv));
    }
    auto time = [&](auto&& f) {
      std::vector<double> per_state;
      for (int r = 0; r < runs; ++r) {
        long n = 0;
        auto start = std::chrono::steady_clock::now();
        double elapsed = 0.0;
        do {
          for (int s = 0; s < states; ++s) f(s);
          n += states;
          elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        } while (elapsed < seconds);
        per_state.push_back(1e9 * elapsed / n);
      }
      std::sort(per_state.begin(), per_state.end());
      return per_state;
    };
    double sink = 0.0;
    auto aba = time([&](int s) { sink += pin::aba(model, data, q[s], v[s], tau[s])[2]; });
    auto derivatives = time([&](int s) {
      pin::computeABADerivatives(model, data, q[s], v[s], tau[s]);
      sink += data.ddq_dq(2, 6);
    });
    std::printf("%s root (nq %d, nv %d): aba %.0f ns per state (fastest of %d, median %.0f); "
                "computeABADerivatives %.0f ns (median %.0f)  [%g]\n",
                free_flyer ? "free-flyer" : "Cardan composite", model.nq, model.nv, aba[0], runs,
                aba[runs / 2], derivatives[0], derivatives[runs / 2], sink * 0.0);
  }
  return 0;
}
