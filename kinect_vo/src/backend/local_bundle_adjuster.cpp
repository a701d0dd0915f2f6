#include "kinect_vo/local_bundle_adjuster.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <exception>
#include <memory>
#include <numeric>

#include <ceres/ceres.h>

namespace kinect_vo {
namespace {

// A point closer than this to the camera plane has no usable projection (the refiner's limit too) [m].
constexpr double kMinDepth = 0.05;
// The refiner's floor on the depth sigma, so a very near point does not outweigh everything else [m].
constexpr double kDepthSigmaFloor = 1e-4;
// Fewer landmarks than this leave a keyframe's pose undetermined (two points with depth leave the rotation about
// the line through them free): such a keyframe is held where it is [-].
constexpr int kMinObservationsPerKeyframe = 3;

// What one keyframe measured of one landmark against where the keyframe's pose and the landmark put it, in
// sigmas: (u, v) through the plain pinhole model and the depth along the optical axis. The pose is the keyframe's
// camera in the world (translation, unit quaternion x y z w), as the pose graph keeps its nodes.
class ReprojectionDepthError {
 public:
  ReprojectionDepthError(const CameraModel& camera, const BundleObservation& observation, double depth_sigma)
      : fx_(camera.fx),
        fy_(camera.fy),
        cx_(camera.cx),
        cy_(camera.cy),
        u_(observation.pixel.x()),
        v_(observation.pixel.y()),
        depth_(observation.depth),
        pixel_sigma_(observation.pixel_sigma),
        depth_sigma_(depth_sigma) {}

  template <typename T>
  bool operator()(const T* t_world_camera, const T* q_world_camera, const T* landmark, T* residual) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t(t_world_camera), world(landmark);
    const Eigen::Map<const Eigen::Quaternion<T>> q(q_world_camera);
    const Eigen::Matrix<T, 3, 1> camera = q.conjugate() * (world - t);
    // Behind the camera there is no pixel: the step that put it there is refused (the solver shortens it).
    if (!(camera.z() > T(kMinDepth))) return false;
    const T inverse_z = T(1.0) / camera.z();
    residual[0] = (T(fx_) * camera.x() * inverse_z + T(cx_) - T(u_)) / T(pixel_sigma_);
    residual[1] = (T(fy_) * camera.y() * inverse_z + T(cy_) - T(v_)) / T(pixel_sigma_);
    residual[2] = (camera.z() - T(depth_)) / T(depth_sigma_);
    return true;
  }

  static ceres::CostFunction* create(const CameraModel& camera, const BundleObservation& observation,
                                     double depth_sigma) {
    return new ceres::AutoDiffCostFunction<ReprojectionDepthError, 3, 3, 4, 3>(
        new ReprojectionDepthError(camera, observation, depth_sigma));
  }

 private:
  double fx_, fy_, cx_, cy_, u_, v_, depth_, pixel_sigma_, depth_sigma_;
};

bool finite(const Eigen::Isometry3d& pose) { return pose.matrix().allFinite(); }

// The observation's camera-frame point under the problem's current values (false when it cannot be projected).
bool inFront(const BundleProblem& problem, const BundleObservation& o) {
  const Eigen::Vector3d camera = problem.world_T_keyframe[o.keyframe].inverse() * problem.landmarks[o.landmark];
  return camera.allFinite() && camera.z() > kMinDepth;
}

// Why the problem cannot be adjusted at all (empty when it can).
std::string checkShape(const BundleProblem& problem, const BundleParams& params) {
  const std::size_t keyframes = problem.world_T_keyframe.size();
  if (keyframes < 2) return "fewer than 2 keyframes";
  if (problem.fixed.size() != keyframes) return "fixed has not one entry per keyframe";
  if (std::none_of(problem.fixed.begin(), problem.fixed.end(), [](bool f) { return f; }))
    return "no fixed keyframe: the problem has no gauge";
  if (std::all_of(problem.fixed.begin(), problem.fixed.end(), [](bool f) { return f; }))
    return "every keyframe is fixed: nothing to adjust";
  if (!problem.camera.validate().empty()) return "camera: " + problem.camera.validate();
  if (!(params.depth_sigma_at_1m > 0.0) || !std::isfinite(params.depth_sigma_at_1m)) return "depth sigma must be > 0";
  if (!(params.huber > 0.0) || !std::isfinite(params.huber)) return "huber must be > 0";
  if (params.max_iterations < 1) return "max_iterations must be >= 1";
  for (const Eigen::Isometry3d& pose : problem.world_T_keyframe)
    if (!finite(pose)) return "a keyframe pose is not finite";
  for (const Eigen::Vector3d& landmark : problem.landmarks)
    if (!landmark.allFinite()) return "a landmark is not finite";
  return std::string();
}

// Union-find over keyframes (0 .. K-1) and landmarks (K ..), for the gauge check.
struct Components {
  explicit Components(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void join(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
  std::vector<int> parent;
};

}  // namespace

BundleReport adjustBundle(BundleProblem& problem, const BundleParams& params) {
  BundleReport report;
  const auto start = std::chrono::steady_clock::now();
  auto finish = [&](std::string message) {
    report.message = std::move(message);
    report.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    return report;
  };
  try {
    const std::string shape = checkShape(problem, params);
    if (!shape.empty()) return finish("refused: " + shape);
    const int keyframes = static_cast<int>(problem.world_T_keyframe.size());
    const int landmarks = static_cast<int>(problem.landmarks.size());

    // The observations that can take part: valid indices, a measurement, and a projection in front of the camera
    // now (a point behind it has no residual to start from). Then the landmarks seen by enough keyframes.
    std::vector<const BundleObservation*> candidates;
    candidates.reserve(problem.observations.size());
    for (const BundleObservation& o : problem.observations) {
      if (o.keyframe < 0 || o.keyframe >= keyframes || o.landmark < 0 || o.landmark >= landmarks) continue;
      if (!o.pixel.allFinite() || !(o.depth > 0.0) || !std::isfinite(o.depth) || !(o.pixel_sigma > 0.0) ||
          !std::isfinite(o.pixel_sigma))
        continue;
      if (!inFront(problem, o)) continue;
      candidates.push_back(&o);
    }
    // Distinct keyframes per landmark: one keyframe seeing a landmark twice does not triangulate it.
    std::vector<int> seen_by(landmarks, 0), last_keyframe(landmarks, -1);
    std::vector<char> seen_pair;  // keyframe x landmark, only when small; otherwise last_keyframe suffices
    const bool dense_pairs = static_cast<std::size_t>(keyframes) * landmarks <= 4000000u;
    if (dense_pairs) seen_pair.assign(static_cast<std::size_t>(keyframes) * landmarks, 0);
    for (const BundleObservation* o : candidates) {
      if (dense_pairs) {
        char& pair = seen_pair[static_cast<std::size_t>(o->keyframe) * landmarks + o->landmark];
        if (!pair) ++seen_by[o->landmark];
        pair = 1;
      } else if (last_keyframe[o->landmark] != o->keyframe) {
        ++seen_by[o->landmark];
        last_keyframe[o->landmark] = o->keyframe;
      }
    }
    const int min_observations = std::max(1, params.min_observations);
    std::vector<const BundleObservation*> used;
    used.reserve(candidates.size());
    for (const BundleObservation* o : candidates)
      if (seen_by[o->landmark] >= min_observations) used.push_back(o);

    // The gauge: every free keyframe that takes part must be tied to a fixed one through shared landmarks, or
    // it (with its landmarks) could float as a whole. Free keyframes that are not are held where they are.
    Components components(static_cast<std::size_t>(keyframes + landmarks));
    for (const BundleObservation* o : used) components.join(o->keyframe, keyframes + o->landmark);
    std::vector<bool> anchored(keyframes + landmarks, false);
    for (int k = 0; k < keyframes; ++k)
      if (problem.fixed[k]) anchored[components.find(k)] = true;
    std::vector<int> free_observations(keyframes, 0);
    for (const BundleObservation* o : used) ++free_observations[o->keyframe];
    std::vector<bool> adjustable(keyframes, false);
    int adjustable_count = 0, held_unanchored = 0, held_weak = 0;
    for (int k = 0; k < keyframes; ++k) {
      if (problem.fixed[k] || free_observations[k] == 0) continue;
      if (free_observations[k] < kMinObservationsPerKeyframe) {
        ++held_weak;
      } else if (anchored[components.find(k)]) {
        adjustable[k] = true;
        ++adjustable_count;
      } else {
        ++held_unanchored;
      }
    }
    if (adjustable_count == 0)
      return finish("refused: no free keyframe shares " + std::to_string(min_observations) +
                    "-keyframe landmarks with a fixed one (" + std::to_string(used.size()) + " usable observations)");
    // Only the observations of the anchored part: a floating component would only add a singular block.
    std::vector<const BundleObservation*> anchored_used;
    anchored_used.reserve(used.size());
    for (const BundleObservation* o : used)
      if (anchored[components.find(o->keyframe)]) anchored_used.push_back(o);

    // Ceres works on plain arrays: translation and quaternion (x y z w, Eigen's order) per keyframe.
    std::vector<std::array<double, 3>> t(keyframes), point(landmarks);
    std::vector<std::array<double, 4>> q(keyframes);
    for (int k = 0; k < keyframes; ++k) {
      Eigen::Map<Eigen::Vector3d>(t[k].data()) = problem.world_T_keyframe[k].translation();
      Eigen::Map<Eigen::Quaterniond>(q[k].data()) =
          Eigen::Quaterniond(problem.world_T_keyframe[k].linear()).normalized();
    }
    for (int l = 0; l < landmarks; ++l) Eigen::Map<Eigen::Vector3d>(point[l].data()) = problem.landmarks[l];

    ceres::Problem::Options problem_options;
    problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem ceres_problem(problem_options);
    ceres::EigenQuaternionManifold quaternion_manifold;
    // Huber on the whole (u, v, depth) residual's norm, as the refiner weighs a correspondence: a wrong match is
    // one outlier, not three. Ceres's rho(s) is twice the refiner's cost, which changes nothing but the scale.
    ceres::HuberLoss loss(params.huber);
    std::vector<bool> landmark_used(landmarks, false);
    for (const BundleObservation* o : anchored_used) {
      const double depth_sigma = params.depth_sigma_at_1m * o->depth * o->depth + kDepthSigmaFloor;
      ceres_problem.AddResidualBlock(ReprojectionDepthError::create(problem.camera, *o, depth_sigma), &loss,
                                     t[o->keyframe].data(), q[o->keyframe].data(), point[o->landmark].data());
      landmark_used[o->landmark] = true;
    }
    auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
    for (int k = 0; k < keyframes; ++k) {
      if (!ceres_problem.HasParameterBlock(t[k].data())) continue;
      ceres_problem.SetManifold(q[k].data(), &quaternion_manifold);
      if (!adjustable[k]) {
        ceres_problem.SetParameterBlockConstant(t[k].data());
        ceres_problem.SetParameterBlockConstant(q[k].data());
      }
      ordering->AddElementToGroup(t[k].data(), 1);
      ordering->AddElementToGroup(q[k].data(), 1);
    }
    for (int l = 0; l < landmarks; ++l) {
      if (!landmark_used[l]) continue;
      ordering->AddElementToGroup(point[l].data(), 0);
      ++report.landmarks_used;
    }
    report.observations_used = anchored_used.size();

    ceres::Solver::Options options;
    // Landmarks first into the Schur complement: what is left is one small dense block per window of keyframes.
    options.linear_solver_type = ceres::DENSE_SCHUR;
    options.linear_solver_ordering = ordering;
    options.max_num_iterations = params.max_iterations;
    options.num_threads = 1;  // the back-end has the second core; the VO has the first
    options.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &ceres_problem, &summary);
    report.initial_cost = summary.initial_cost;
    report.final_cost = summary.final_cost;
    report.iterations = static_cast<int>(summary.iterations.size());
    if (!summary.IsSolutionUsable()) return finish("not usable: " + summary.BriefReport());

    // Write back only what is finite, and only all of it: a half-updated window is worse than none.
    std::vector<Eigen::Isometry3d> poses = problem.world_T_keyframe;
    for (int k = 0; k < keyframes; ++k) {
      if (!adjustable[k]) continue;
      Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
      pose.linear() = Eigen::Map<const Eigen::Quaterniond>(q[k].data()).normalized().toRotationMatrix();
      pose.translation() = Eigen::Map<const Eigen::Vector3d>(t[k].data());
      if (!finite(pose)) return finish("not usable: a pose came out non-finite");
      poses[k] = pose;
    }
    for (int l = 0; l < landmarks; ++l)
      if (landmark_used[l] && !Eigen::Map<const Eigen::Vector3d>(point[l].data()).allFinite())
        return finish("not usable: a landmark came out non-finite");
    problem.world_T_keyframe.swap(poses);
    for (int l = 0; l < landmarks; ++l)
      if (landmark_used[l]) problem.landmarks[l] = Eigen::Map<const Eigen::Vector3d>(point[l].data());
    report.usable = true;
    std::string message = summary.BriefReport();
    if (held_unanchored > 0)
      message += "; " + std::to_string(held_unanchored) + " free keyframe(s) not tied to a fixed one were held";
    if (held_weak > 0)
      message += "; " + std::to_string(held_weak) + " free keyframe(s) with fewer than " +
                 std::to_string(kMinObservationsPerKeyframe) + " landmarks were held";
    return finish(message);
  } catch (const std::exception& e) {
    report.usable = false;
    return finish(std::string("failed: ") + e.what());
  } catch (...) {
    report.usable = false;
    return finish("failed: unknown exception");
  }
}

}  // namespace kinect_vo
