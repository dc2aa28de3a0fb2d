// Solves a BAL problem with Ceres, the same way `monocle ba` / the optim benchmark do: camera
// intrinsics (f, k1, k2) held constant, the first FIX cameras held fixed, Huber loss of scale 1
// pixel, ITER Levenberg-Marquardt iterations, Schur-complement linear solver. Prints the best
// wall time of REPEAT solves from the same start, and the costs.
//
// Build: g++ -O3 -std=c++17 scripts/ceres_ba.cc $(pkg-config --cflags --libs eigen3) -lceres -lglog
// Run:   ceres_ba FILE.bal FIX ITER REPEAT THREADS

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <vector>

namespace {

struct Bal {
  int cameras = 0, points = 0, observations = 0;
  std::vector<int> cam, pt;
  std::vector<double> px;      // 2 per observation
  std::vector<double> params;  // 9 per camera, then 3 per point
};

bool read_bal(const char* path, Bal* b) {
  std::ifstream in(path);
  if (!(in >> b->cameras >> b->points >> b->observations)) return false;
  b->cam.resize(b->observations);
  b->pt.resize(b->observations);
  b->px.resize(2 * b->observations);
  for (int i = 0; i < b->observations; ++i) {
    if (!(in >> b->cam[i] >> b->pt[i] >> b->px[2 * i] >> b->px[2 * i + 1])) return false;
  }
  b->params.resize(9 * b->cameras + 3 * b->points);
  for (double& v : b->params) {
    if (!(in >> v)) return false;
  }
  return true;
}

// BAL projection: P = R(ω) X + t, p = −P / P_z, pixel = f (1 + k1 |p|² + k2 |p|⁴) p.
struct Reprojection {
  Reprojection(double u, double v, const double* intrinsics)
      : u(u), v(v), f(intrinsics[0]), k1(intrinsics[1]), k2(intrinsics[2]) {}
  template <typename T>
  bool operator()(const T* pose, const T* point, T* r) const {
    T p[3];
    ceres::AngleAxisRotatePoint(pose, point, p);
    p[0] += pose[3];
    p[1] += pose[4];
    p[2] += pose[5];
    const T x = -p[0] / p[2], y = -p[1] / p[2];
    const T r2 = x * x + y * y;
    const T d = T(1.0) + r2 * (T(k1) + T(k2) * r2);
    r[0] = T(f) * d * x - T(u);
    r[1] = T(f) * d * y - T(v);
    return true;
  }
  double u, v, f, k1, k2;
};

}  // namespace

int main(int argc, char** argv) {
  if (argc < 6) {
    std::fprintf(stderr, "usage: %s FILE.bal FIX ITER REPEAT THREADS\n", argv[0]);
    return 2;
  }
  Bal bal;
  if (!read_bal(argv[1], &bal)) {
    std::fprintf(stderr, "%s: not a BAL file\n", argv[1]);
    return 1;
  }
  const int fix = std::atoi(argv[2]), iters = std::atoi(argv[3]);
  const int repeat = std::atoi(argv[4]), threads = std::atoi(argv[5]);
  double best = 1e30, initial = 0, final_cost = 0;
  int iterations = 0;
  for (int rep = 0; rep < repeat; ++rep) {
    // Poses (6) and points (3) as parameter blocks; intrinsics stay in the cost functors.
    std::vector<double> poses(6 * bal.cameras), points(bal.params.begin() + 9 * bal.cameras,
                                                        bal.params.end());
    for (int c = 0; c < bal.cameras; ++c)
      for (int k = 0; k < 6; ++k) poses[6 * c + k] = bal.params[9 * c + k];
    ceres::Problem::Options po;
    po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    ceres::HuberLoss huber(1.0);
    for (int i = 0; i < bal.observations; ++i) {
      auto* cost = new ceres::AutoDiffCostFunction<Reprojection, 2, 6, 3>(
          new Reprojection(bal.px[2 * i], bal.px[2 * i + 1], &bal.params[9 * bal.cam[i] + 6]));
      problem.AddResidualBlock(cost, &huber, &poses[6 * bal.cam[i]], &points[3 * bal.pt[i]]);
    }
    for (int c = 0; c < fix && c < bal.cameras; ++c) problem.SetParameterBlockConstant(&poses[6 * c]);
    ceres::Solver::Options o;
    o.linear_solver_type = bal.cameras <= 150 ? ceres::DENSE_SCHUR : ceres::SPARSE_SCHUR;
    o.max_num_iterations = iters;
    o.num_threads = threads;
    o.minimizer_progress_to_stdout = false;
    o.logging_type = ceres::SILENT;
    o.function_tolerance = 1e-8;
    ceres::Solver::Summary s;
    const auto t0 = std::chrono::steady_clock::now();
    ceres::Solve(o, &problem, &s);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (ms < best) best = ms;
    // Ceres reports ½ Σ ρ; the optim crate reports Σ ρ.
    initial = 2 * s.initial_cost;
    final_cost = 2 * s.final_cost;
    iterations = static_cast<int>(s.iterations.size()) - 1;
  }
  std::printf("{\"ms\": %.4f, \"initial_cost\": %.6f, \"final_cost\": %.6f, \"iterations\": %d}\n",
              best, initial, final_cost, iterations);
  return 0;
}
