// Pinocchio's timings for armsweep's Puma 560 (the same standard-DH links,
// masses, centres of mass and inertias as the built-in robot `puma560`,
// without motors), on this machine: forward dynamics by ABA, inverse
// dynamics by RNEA, the mass matrix by CRBA. Also prints RNEA and ABA at one
// fixed state, which tests/dynamics.rs holds armsweep's results against.
//
//   bash benches/pinocchio/run.sh   (installs Pinocchio from PyPI, builds, runs)
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>


#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

namespace pin = pinocchio;

struct Link {
  double a, d, alpha, mass, com[3], inertia[3];
};

// armsweep's puma560 (engine/study/src/robots.rs), standard DH.
static const Link kLinks[6] = {
    {0.0, 0.67183, M_PI / 2, 0.0, {0.0, 0.0, 0.0}, {0.0, 0.35, 0.0}},
    {0.4318, 0.0, 0.0, 17.4, {-0.3638, 0.006, 0.2275}, {0.13, 0.524, 0.539}},
    {0.0203, 0.15005, -M_PI / 2, 4.8, {-0.0203, -0.0141, 0.070}, {0.066, 0.086, 0.0125}},
    {0.0, 0.4318, M_PI / 2, 0.82, {0.0, 0.019, 0.0}, {1.8e-3, 1.3e-3, 1.8e-3}},
    {0.0, 0.0, -M_PI / 2, 0.34, {0.0, 0.0, 0.0}, {0.3e-3, 0.4e-3, 0.3e-3}},
    {0.0, 0.0, 0.0, 0.09, {0.0, 0.0, 0.032}, {0.15e-3, 0.15e-3, 0.04e-3}},
};

// Joint j turns about z of DH frame j-1; DH frame j is the joint frame
// moved by Tz(d) Tx(a) Rx(alpha), where link j's inertia is given.
static pin::Model puma560() {
  pin::Model model;
  pin::SE3 placement = pin::SE3::Identity();
  pin::JointIndex parent = 0;
  for (const Link &l : kLinks) {
    parent = model.addJoint(parent, pin::JointModelRZ(), placement, "j");
    Eigen::Matrix3d rx;
    rx << 1, 0, 0, 0, std::cos(l.alpha), -std::sin(l.alpha), 0, std::sin(l.alpha),
        std::cos(l.alpha);
    pin::SE3 dh(rx, Eigen::Vector3d(l.a, 0.0, l.d));
    Eigen::Matrix3d i = Eigen::Vector3d(l.inertia[0], l.inertia[1], l.inertia[2]).asDiagonal();
    pin::Inertia body(l.mass, Eigen::Vector3d(l.com[0], l.com[1], l.com[2]), i);
    model.appendBodyToJoint(parent, body, dh);
    placement = dh;
  }
  model.gravity.linear(Eigen::Vector3d(0.0, 0.0, -9.81));
  return model;
}

template <class F> static double ns_per_call(int calls, F f) {
  auto start = std::chrono::steady_clock::now();
  for (int k = 0; k < calls; ++k) f(k);
  auto stop = std::chrono::steady_clock::now();
  return std::chrono::duration<double, std::nano>(stop - start).count() / calls;
}

int main() {
  pin::Model model = puma560();
  pin::Data data(model);
  const int states = 1024, calls = 2000000;
  std::vector<Eigen::VectorXd> q(states), v(states), tau(states);
  for (int s = 0; s < states; ++s) {
    q[s] = Eigen::VectorXd::Random(6);
    v[s] = Eigen::VectorXd::Random(6);
    tau[s] = 10.0 * Eigen::VectorXd::Random(6);
  }
  double sink = 0.0;
  for (int round = 0; round < 2; ++round) {  // the first round warms up
    double aba = ns_per_call(calls, [&](int k) {
      sink += pin::aba(model, data, q[k % states], v[k % states], tau[k % states])[0];
    });
    double rnea = ns_per_call(calls, [&](int k) {
      sink += pin::rnea(model, data, q[k % states], v[k % states], tau[k % states])[0];
    });
    double crba = ns_per_call(calls, [&](int k) {
      sink += pin::crba(model, data, q[k % states])(0, 0);
    });
    if (round == 1)
      std::printf("pinocchio %s puma560: aba %.1f ns, rnea %.1f ns, crba %.1f ns\n",
                  PINOCCHIO_VERSION, aba, rnea, crba);
  }
  // The fixed state of tests/dynamics.rs.
  Eigen::VectorXd q0(6), v0(6), a0(6), t0(6);
  q0 << 0.1, -0.4, 0.7, 0.3, -0.9, 1.2;
  v0 << 0.5, -0.2, 0.3, -0.6, 0.4, 0.1;
  a0 << -0.3, 0.8, 0.2, 0.5, -0.7, 0.9;
  t0 << 3.0, -20.0, 5.0, 0.2, -0.1, 0.05;
  Eigen::VectorXd r = pin::rnea(model, data, q0, v0, a0);
  Eigen::VectorXd f = pin::aba(model, data, q0, v0, t0);
  std::printf("rnea at the fixed state:");
  for (int i = 0; i < 6; ++i) std::printf(" %.17g", r[i]);
  std::printf("\naba at the fixed state:");
  for (int i = 0; i < 6; ++i) std::printf(" %.17g", f[i]);
  std::printf("\n(checksum %g)\n", sink);
  return 0;
}
