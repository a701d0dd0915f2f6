#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "kinect_vo/local_bundle_adjuster.h"

namespace kinect_vo {
namespace {

CameraModel kinect() {
  CameraModel camera;
  camera.fx = 525.0;
  camera.fy = 525.0;
  camera.cx = 319.5;
  camera.cy = 239.5;
  return camera;
}

Eigen::Isometry3d poseAt(const Eigen::Vector3d& position, double yaw, double pitch) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  // Optical frame: z forward, y down; yaw turns about y, pitch about x.
  pose.linear() =
      (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  pose.translation() = position;
  return pose;
}

Eigen::Isometry3d perturbed(const Eigen::Isometry3d& pose, const Eigen::Vector3d& dt, const Eigen::Vector3d& dr) {
  Eigen::Isometry3d d = Eigen::Isometry3d::Identity();
  if (dr.norm() > 0) d.linear() = Eigen::AngleAxisd(dr.norm(), dr.normalized()).toRotationMatrix();
  d.translation() = dt;
  return pose * d;
}

double translationError(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}

double rotationErrorDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180.0 / M_PI;
}

// A window of keyframes moving sideways past a wall of landmarks 1.5-3.5 m away, each keyframe measuring every
// landmark it sees with the Kinect's noise (1 px, 3 mm at 1 m growing with z^2). The problem starts from the
// true poses with the free ones perturbed, and landmarks back-projected from the first keyframe that sees them
// through its (perturbed) pose: as the VO hands them over.
struct Scene {
  std::vector<Eigen::Isometry3d> truth;
  std::vector<Eigen::Vector3d> true_landmarks;
  BundleProblem problem;
  std::vector<bool> outlier;  // per observation
};

Scene makeScene(unsigned seed, int keyframes, int landmarks, int fixed_count, double outlier_fraction = 0.0) {
  Scene s;
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  s.problem.camera = kinect();
  for (int k = 0; k < keyframes; ++k)
    s.truth.push_back(poseAt(Eigen::Vector3d(0.12 * k, 0.02 * std::sin(k), 0.03 * k), 0.04 * k, 0.02 * std::cos(k)));
  for (int l = 0; l < landmarks; ++l)
    s.true_landmarks.emplace_back(-1.2 + 3.0 * u(rng), -0.9 + 1.8 * u(rng), 1.5 + 2.0 * u(rng));

  s.problem.world_T_keyframe = s.truth;
  s.problem.fixed.assign(keyframes, false);
  for (int k = 0; k < fixed_count; ++k) s.problem.fixed[k] = true;
  for (int k = fixed_count; k < keyframes; ++k)
    s.problem.world_T_keyframe[k] = perturbed(s.truth[k], Eigen::Vector3d(n(rng), n(rng), n(rng)) * 0.02,
                                              Eigen::Vector3d(n(rng), n(rng), n(rng)) * 0.01);
  // One keyframe far off, as after a poor VO step.
  if (keyframes > fixed_count + 1)
    s.problem.world_T_keyframe[keyframes - 2] =
        perturbed(s.truth[keyframes - 2], Eigen::Vector3d(0.08, -0.05, 0.06), Eigen::Vector3d(0.03, -0.05, 0.04));

  s.problem.landmarks.assign(landmarks, Eigen::Vector3d::Zero());
  std::vector<bool> initialised(landmarks, false);
  const CameraModel camera = s.problem.camera;
  for (int k = 0; k < keyframes; ++k)
    for (int l = 0; l < landmarks; ++l) {
      const Eigen::Vector3d p = s.truth[k].inverse() * s.true_landmarks[l];
      if (p.z() < 0.3) continue;
      const Eigen::Vector2d pixel(camera.fx * p.x() / p.z() + camera.cx, camera.fy * p.y() / p.z() + camera.cy);
      if (pixel.x() < 0 || pixel.y() < 0 || pixel.x() >= camera.width || pixel.y() >= camera.height) continue;
      BundleObservation o;
      o.keyframe = k;
      o.landmark = l;
      o.pixel_sigma = 1.0;
      o.pixel = pixel + Eigen::Vector2d(n(rng), n(rng)) * o.pixel_sigma;
      o.depth = p.z() + n(rng) * 0.003 * p.z() * p.z();
      const bool wrong = u(rng) < outlier_fraction;
      if (wrong) {  // a wrong match: another place in the image, another depth
        o.pixel += Eigen::Vector2d(40.0 + 40.0 * u(rng), -30.0 - 40.0 * u(rng));
        o.depth += 0.3 + 0.3 * u(rng);
      }
      s.problem.observations.push_back(o);
      s.outlier.push_back(wrong);
      if (!initialised[l]) {
        const Eigen::Vector3d measured((o.pixel.x() - camera.cx) / camera.fx * o.depth,
                                       (o.pixel.y() - camera.cy) / camera.fy * o.depth, o.depth);
        s.problem.landmarks[l] = s.problem.world_T_keyframe[k] * measured;
        initialised[l] = true;
      }
    }
  return s;
}

double worstTranslationError(const Scene& s) {
  double worst = 0.0;
  for (std::size_t k = 0; k < s.truth.size(); ++k)
    worst = std::max(worst, translationError(s.problem.world_T_keyframe[k], s.truth[k]));
  return worst;
}

double worstRotationErrorDeg(const Scene& s) {
  double worst = 0.0;
  for (std::size_t k = 0; k < s.truth.size(); ++k)
    worst = std::max(worst, rotationErrorDeg(s.problem.world_T_keyframe[k], s.truth[k]));
  return worst;
}

// Landmarks at least two keyframes see (the ones an adjustment can place).
std::vector<bool> sharedLandmarks(const BundleProblem& problem) {
  std::vector<int> first(problem.landmarks.size(), -1);
  std::vector<bool> shared(problem.landmarks.size(), false);
  for (const BundleObservation& o : problem.observations) {
    if (first[o.landmark] < 0) first[o.landmark] = o.keyframe;
    if (first[o.landmark] != o.keyframe) shared[o.landmark] = true;
  }
  return shared;
}

TEST(BundleAdjuster, ConvergesToTheTruthWithinTheNoise) {
  for (unsigned seed = 1; seed <= 3; ++seed) {
    Scene s = makeScene(seed, 8, 300, 1);
    ASSERT_GT(worstTranslationError(s), 0.05);
    ASSERT_GT(worstRotationErrorDeg(s), 2.0);
    // The same measurements adjusted from the true poses and landmarks: where the noise puts the optimum.
    Scene from_truth = s;
    from_truth.problem.world_T_keyframe = s.truth;
    from_truth.problem.landmarks = s.true_landmarks;
    BundleParams params;
    params.max_iterations = 20;
    ASSERT_TRUE(adjustBundle(from_truth.problem, params).usable);

    const BundleReport report = adjustBundle(s.problem, params);
    ASSERT_TRUE(report.usable) << report.message;
    EXPECT_LT(report.final_cost, 0.1 * report.initial_cost);
    const std::vector<bool> shared = sharedLandmarks(s.problem);
    EXPECT_EQ(report.landmarks_used, static_cast<std::size_t>(std::count(shared.begin(), shared.end(), true)));
    EXPECT_GT(report.landmarks_used, 250u);
    // Whitened residuals of Gaussian noise: 2 x cost / residuals comes out near 1 at the optimum.
    const double per_residual = 2.0 * report.final_cost / (3.0 * report.observations_used);
    EXPECT_GT(per_residual, 0.6) << "seed " << seed;
    EXPECT_LT(per_residual, 1.2) << "seed " << seed;
    // The optimum of the noise, reached from 5-10 cm and degrees away ...
    for (std::size_t k = 0; k < s.truth.size(); ++k) {
      EXPECT_LT(translationError(s.problem.world_T_keyframe[k], from_truth.problem.world_T_keyframe[k]), 2e-4)
          << "seed " << seed << " keyframe " << k;
      EXPECT_LT(rotationErrorDeg(s.problem.world_T_keyframe[k], from_truth.problem.world_T_keyframe[k]), 0.005)
          << "seed " << seed << " keyframe " << k;
    }
    // ... which is within the noise of the truth: 1 px and 0.3-4 cm of depth on ~300 points over a narrow view.
    EXPECT_LT(worstTranslationError(s), 0.01) << "seed " << seed;
    EXPECT_LT(worstRotationErrorDeg(s), 0.25) << "seed " << seed;
    double landmark_error = 0.0;
    for (std::size_t l = 0; l < s.true_landmarks.size(); ++l)
      if (shared[l]) landmark_error += (s.problem.landmarks[l] - s.true_landmarks[l]).norm() / report.landmarks_used;
    EXPECT_LT(landmark_error, 0.02) << "seed " << seed;
  }
}

TEST(BundleAdjuster, FixedKeyframesStayPut) {
  Scene s = makeScene(4, 6, 200, 2);
  // Fixed keyframes off the truth: the adjuster must not pull them back, the others follow them.
  s.problem.world_T_keyframe[1] =
      perturbed(s.truth[1], Eigen::Vector3d(0.01, 0.0, -0.01), Eigen::Vector3d(0.0, 0.01, 0.0));
  const std::vector<Eigen::Isometry3d> before = s.problem.world_T_keyframe;
  const BundleReport report = adjustBundle(s.problem);
  ASSERT_TRUE(report.usable) << report.message;
  for (int k = 0; k < 2; ++k) EXPECT_TRUE(s.problem.world_T_keyframe[k].isApprox(before[k], 0.0)) << k;
  bool moved = false;
  for (int k = 2; k < 6; ++k) moved = moved || !s.problem.world_T_keyframe[k].isApprox(before[k], 1e-6);
  EXPECT_TRUE(moved);
}

TEST(BundleAdjuster, OutliersAreDownWeighted) {
  Scene robust = makeScene(5, 8, 300, 1, 0.15);
  Scene plain = robust;
  const BundleReport report = adjustBundle(robust.problem);
  ASSERT_TRUE(report.usable) << report.message;
  EXPECT_LT(worstTranslationError(robust), 0.006);
  EXPECT_LT(worstRotationErrorDeg(robust), 0.15);

  // The same problem with the Huber threshold beyond every residual is least squares: the wrong matches pull.
  BundleParams least_squares;
  least_squares.huber = 1e6;
  ASSERT_TRUE(adjustBundle(plain.problem, least_squares).usable);
  EXPECT_GT(worstTranslationError(plain), 2.0 * worstTranslationError(robust));

  // The wrong matches are left with their large residuals rather than fitted.
  const CameraModel camera = robust.problem.camera;
  int large = 0, outliers = 0;
  for (std::size_t i = 0; i < robust.problem.observations.size(); ++i) {
    if (!robust.outlier[i]) continue;
    ++outliers;
    const BundleObservation& o = robust.problem.observations[i];
    const Eigen::Vector3d p =
        robust.problem.world_T_keyframe[o.keyframe].inverse() * robust.problem.landmarks[o.landmark];
    const Eigen::Vector2d pixel(camera.fx * p.x() / p.z() + camera.cx, camera.fy * p.y() / p.z() + camera.cy);
    if ((pixel - o.pixel).norm() > 20.0) ++large;
  }
  ASSERT_GT(outliers, 50);
  EXPECT_GT(large, 0.9 * outliers);
}

TEST(BundleAdjuster, LandmarksSeenByTooFewKeyframesAreLeftOut) {
  Scene s = makeScene(6, 5, 150, 1);
  // One more landmark that only the last keyframe sees: it must not move, and it is not counted.
  const Eigen::Vector3d lonely = s.problem.world_T_keyframe[4] * Eigen::Vector3d(0.1, 0.1, 2.0);
  s.problem.landmarks.push_back(lonely);
  BundleObservation o;
  o.keyframe = 4;
  o.landmark = 150;
  o.pixel = Eigen::Vector2d(350.0, 260.0);
  o.depth = 2.2;
  s.problem.observations.push_back(o);
  const std::vector<bool> shared = sharedLandmarks(s.problem);
  const BundleReport report = adjustBundle(s.problem);
  ASSERT_TRUE(report.usable) << report.message;
  EXPECT_FALSE(shared[150]);
  EXPECT_EQ(report.landmarks_used, static_cast<std::size_t>(std::count(shared.begin(), shared.end(), true)));
  EXPECT_TRUE(s.problem.landmarks[150].isApprox(lonely, 0.0));
}

TEST(BundleAdjuster, FreeKeyframeNotTiedToAFixedOneIsHeld) {
  Scene s = makeScene(7, 5, 150, 1);
  // A sixth keyframe that sees only landmarks nobody else sees: its pose has no reference, so it stays.
  const int extra = 5;
  s.problem.world_T_keyframe.push_back(poseAt(Eigen::Vector3d(5, 0, 0), 0.0, 0.0));
  s.problem.fixed.push_back(false);
  const Eigen::Isometry3d extra_pose = s.problem.world_T_keyframe[extra];
  for (int i = 0; i < 10; ++i) {
    const int id = static_cast<int>(s.problem.landmarks.size());
    s.problem.landmarks.push_back(extra_pose * Eigen::Vector3d(0.1 * i - 0.5, 0.05 * i, 2.0));
    for (int view = 0; view < 2; ++view) {  // two observations, but from one keyframe
      BundleObservation o;
      o.keyframe = extra;
      o.landmark = id;
      const Eigen::Vector3d p = extra_pose.inverse() * s.problem.landmarks[id];
      o.pixel = Eigen::Vector2d(525.0 * p.x() / p.z() + 319.5 + view, 525.0 * p.y() / p.z() + 239.5);
      o.depth = p.z();
      s.problem.observations.push_back(o);
    }
  }
  BundleParams params;
  params.min_observations = 1;  // let the extra keyframe's landmarks in, so only the gauge check holds it
  const BundleReport report = adjustBundle(s.problem, params);
  ASSERT_TRUE(report.usable) << report.message;
  EXPECT_TRUE(s.problem.world_T_keyframe[extra].isApprox(extra_pose, 0.0));
  EXPECT_NE(report.message.find("not tied to a fixed one"), std::string::npos) << report.message;
}

TEST(BundleAdjuster, PosePriorsPlaceAKeyframeTheLandmarksCannot) {
  Scene s = makeScene(10, 5, 150, 1);
  // The last keyframe loses every landmark: held without a prior, placed by its prior (the true motion from
  // keyframe 3, tight) with one.
  const int last = 4;
  std::vector<BundleObservation> kept;
  for (const BundleObservation& o : s.problem.observations)
    if (o.keyframe != last) kept.push_back(o);
  s.problem.observations = kept;
  s.problem.world_T_keyframe[last] =
      perturbed(s.truth[last], Eigen::Vector3d(-0.06, 0.04, 0.05), Eigen::Vector3d(0.02, 0.03, -0.04));
  const Eigen::Isometry3d start = s.problem.world_T_keyframe[last];
  Scene without = s;
  ASSERT_TRUE(adjustBundle(without.problem).usable);
  EXPECT_TRUE(without.problem.world_T_keyframe[last].isApprox(start, 0.0));

  BundlePosePrior prior;
  prior.from = 3;
  prior.to = last;
  prior.from_T_to = s.truth[3].inverse() * s.truth[last];
  prior.sigma_translation = 1e-4;
  prior.sigma_rotation = 1e-4;
  s.problem.priors.push_back(prior);
  BundlePosePrior broken = prior;  // a prior to a keyframe that is not there is skipped
  broken.to = 17;
  s.problem.priors.push_back(broken);
  const BundleReport report = adjustBundle(s.problem);
  ASSERT_TRUE(report.usable) << report.message;
  EXPECT_GT(translationError(start, s.truth[last]), 0.05);
  EXPECT_LT(translationError(s.problem.world_T_keyframe[last], s.truth[last]), 0.01);
  EXPECT_LT(rotationErrorDeg(s.problem.world_T_keyframe[last], s.truth[last]), 0.25);
}

void expectRefusedAndUnchanged(BundleProblem problem, const BundleParams& params, const char* what) {
  const BundleProblem before = problem;
  const BundleReport report = adjustBundle(problem, params);
  EXPECT_FALSE(report.usable) << what;
  EXPECT_FALSE(report.message.empty()) << what;
  ASSERT_EQ(problem.world_T_keyframe.size(), before.world_T_keyframe.size()) << what;
  for (std::size_t k = 0; k < before.world_T_keyframe.size(); ++k)
    EXPECT_TRUE(problem.world_T_keyframe[k].matrix().cwiseEqual(before.world_T_keyframe[k].matrix()).all() ||
                !before.world_T_keyframe[k].matrix().allFinite())
        << what;
  ASSERT_EQ(problem.landmarks.size(), before.landmarks.size()) << what;
  for (std::size_t l = 0; l < before.landmarks.size(); ++l)
    EXPECT_TRUE(problem.landmarks[l] == before.landmarks[l] || !before.landmarks[l].allFinite()) << what;
}

TEST(BundleAdjuster, DegenerateProblemsAreRefused) {
  const Scene s = makeScene(8, 5, 100, 1);
  const BundleParams params;

  BundleProblem no_gauge = s.problem;
  no_gauge.fixed.assign(5, false);
  expectRefusedAndUnchanged(no_gauge, params, "no fixed keyframe");

  BundleProblem all_fixed = s.problem;
  all_fixed.fixed.assign(5, true);
  expectRefusedAndUnchanged(all_fixed, params, "all fixed");

  BundleProblem wrong_size = s.problem;
  wrong_size.fixed.pop_back();
  expectRefusedAndUnchanged(wrong_size, params, "fixed of the wrong size");

  BundleProblem one_keyframe = s.problem;
  one_keyframe.world_T_keyframe.resize(1);
  one_keyframe.fixed.resize(1);
  expectRefusedAndUnchanged(one_keyframe, params, "one keyframe");

  BundleProblem nan_pose = s.problem;
  nan_pose.world_T_keyframe[2].translation().x() = std::numeric_limits<double>::quiet_NaN();
  expectRefusedAndUnchanged(nan_pose, params, "NaN pose");

  BundleProblem nan_landmark = s.problem;
  nan_landmark.landmarks[3].y() = std::numeric_limits<double>::infinity();
  expectRefusedAndUnchanged(nan_landmark, params, "infinite landmark");

  BundleProblem no_camera = s.problem;
  no_camera.camera.fx = 0.0;
  expectRefusedAndUnchanged(no_camera, params, "no focal length");

  // Every landmark seen by one keyframe only: nothing ties the free keyframes to the fixed one.
  BundleProblem unshared = s.problem;
  std::vector<BundleObservation> first_only;
  std::vector<bool> taken(unshared.landmarks.size(), false);
  for (const BundleObservation& o : unshared.observations)
    if (!taken[o.landmark]) {
      taken[o.landmark] = true;
      first_only.push_back(o);
    }
  unshared.observations = first_only;
  expectRefusedAndUnchanged(unshared, params, "no shared landmark");

  BundleProblem no_observations = s.problem;
  no_observations.observations.clear();
  expectRefusedAndUnchanged(no_observations, params, "no observations");

  BundleParams bad_sigma;
  bad_sigma.depth_sigma_at_1m = 0.0;
  expectRefusedAndUnchanged(s.problem, bad_sigma, "zero depth sigma");
}

TEST(BundleAdjuster, BadObservationsAreSkippedNotFatal) {
  Scene s = makeScene(9, 5, 150, 1);
  const std::size_t good = s.problem.observations.size();
  BundleObservation o = s.problem.observations.front();
  o.landmark = 100000;  // no such landmark
  s.problem.observations.push_back(o);
  o = s.problem.observations.front();
  o.depth = std::numeric_limits<double>::quiet_NaN();
  s.problem.observations.push_back(o);
  o = s.problem.observations.front();
  o.keyframe = -1;
  s.problem.observations.push_back(o);
  o = s.problem.observations.front();
  o.pixel_sigma = 0.0;
  s.problem.observations.push_back(o);
  // A landmark behind the keyframe that observes it.
  s.problem.landmarks.push_back(s.problem.world_T_keyframe[2] * Eigen::Vector3d(0, 0, -1));
  o = s.problem.observations.front();
  o.keyframe = 2;
  o.landmark = static_cast<int>(s.problem.landmarks.size()) - 1;
  s.problem.observations.push_back(o);
  o.keyframe = 3;
  s.problem.observations.push_back(o);
  const BundleReport report = adjustBundle(s.problem);
  ASSERT_TRUE(report.usable) << report.message;
  EXPECT_LE(report.observations_used, good);
  EXPECT_LT(worstTranslationError(s), 0.01);
  for (const Eigen::Isometry3d& pose : s.problem.world_T_keyframe) EXPECT_TRUE(pose.matrix().allFinite());
}

}  // namespace
}  // namespace kinect_vo
