// kinect_vo_bundle_bench: does local bundle adjustment (local_bundle_adjuster.h) pay on real sequences? Runs the
// VO (Tracker, one thread, frames in order as kinect_vo_offline --sequential) over a TUM-format sequence, takes a
// keyframe whenever a tracked frame is --keyframe-distance or --keyframe-angle from the last one (the back-end's
// rule, BackendParams), and replays the keyframes through a sliding-window bundle adjustment for each window size:
// at every new keyframe, the last N keyframes and the landmarks they share, the oldest --fixed of them held.
// The VO never sees the adjusted poses (the back-end does not feed them back either), so one VO run serves every
// window. Prints markdown tables against the ground truth:
//   keyframes: ATE (rigidly aligned RMSE) and the RPE between consecutive keyframes (RMSE), raw VO against after
//              the adjustment (each keyframe as it is after its last window);
//   frames:    ATE and RPE over 1 s of every frame re-expressed relative to its keyframe (what the corrected
//              trajectory.txt is), raw VO against after the adjustment;
//   CPU:       thread CPU time per adjustment [ms] (median, p90, max) and what the problems held.
//   kinect_vo_bundle_bench [options] DATASET_DIR [DATASET_DIR ...]

#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "kinect_vo/feature_frontend.h"
#include "kinect_vo/landmark_map.h"
#include "kinect_vo/local_bundle_adjuster.h"
#include "kinect_vo/matching.h"
#include "kinect_vo/tracker.h"
#include "kinect_vo/tum_dataset.h"
#include "kinect_vo/vo_config.h"
#include "percentile.h"

namespace {

const char* const kUsage =
    "usage: kinect_vo_bundle_bench [options] DATASET_DIR [DATASET_DIR ...]\n"
    "  --config NAME|FILE     VO configuration (default: default); its back-end is switched off\n"
    "  --windows A,B,...      window sizes in keyframes (default 5,8,12)\n"
    "  --fixed K              oldest keyframes of each window held fixed (default 1)\n"
    "  --keyframe-distance M  a keyframe this far from the last one (default 0.20)\n"
    "  --keyframe-angle DEG   ... or turned this far (default 15)\n"
    "  --iterations N         Levenberg-Marquardt iterations per adjustment (default 10)\n"
    "  --min-observations N   keyframes a landmark needs to take part (default 2)\n"
    "  --max-frames N         only the first N frames\n"
    "  --out DIR              also write DIR/<sequence>_keyframes_{vo,ba<N>}.txt (TUM format)\n"
    "  --no-match             landmarks only as the VO's ids say (no guided matching of each new keyframe against\n"
    "                         the window's landmarks)\n"
    "  --match-radius PX      guided matching radius (default 8)\n"
    "  --match-distance BITS  guided matching Hamming distance (default: the configuration's)\n"
    "  --prior M,DEG          also the VO's motion between consecutive keyframes as a prior of these sigmas\n"
    "  --depth-sigma-factor F the adjustment's depth sigma is F times the VO's (default 1)\n"
    "  --from-truth           a diagnosis: the keyframes start at the ground truth (aligned to the VO) instead of the\n"
    "                         VO's poses; the adjustment then shows where the measurements alone pull them\n"
    "  --verbose              one line per adjustment on stderr\n";

double threadCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

double angleDeg(const Eigen::Matrix3d& r) { return Eigen::AngleAxisd(r).angle() * 180.0 / M_PI; }

struct GroundTruth {
  std::vector<double> stamps;
  std::vector<Eigen::Isometry3d> poses;
  // The pose nearest in time within 20 ms (the TUM benchmark's association).
  bool at(double t, Eigen::Isometry3d& pose) const {
    const auto it = std::lower_bound(stamps.begin(), stamps.end(), t);
    std::size_t best = stamps.size();
    double best_dt = 0.02;
    for (auto c : {it, it == stamps.begin() ? it : it - 1}) {
      if (c == stamps.end()) continue;
      const double dt = std::abs(*c - t);
      if (dt <= best_dt) {
        best_dt = dt;
        best = static_cast<std::size_t>(c - stamps.begin());
      }
    }
    if (best == stamps.size()) return false;
    pose = poses[best];
    return true;
  }
};

std::string readGroundTruth(const std::string& path, GroundTruth& gt) {
  std::ifstream in(path);
  if (!in) return "cannot open " + path;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    double t, x, y, z, qx, qy, qz, qw;
    if (!(s >> t >> x >> y >> z >> qx >> qy >> qz >> qw)) continue;
    if (!gt.stamps.empty() && t <= gt.stamps.back()) continue;
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix();
    pose.translation() = Eigen::Vector3d(x, y, z);
    gt.stamps.push_back(t);
    gt.poses.push_back(pose);
  }
  return gt.stamps.empty() ? path + ": no poses" : "";
}

// One measurement of a keyframe: the feature's landmark (slot and generation: cull_stale reuses slots) and what
// the keyframe saw of it, as the VO's refiner sees it (plain pinhole pixel of the back-projected point, its depth).
struct KeyframeObservation {
  std::int64_t landmark_key = 0;
  Eigen::Vector2d pixel;
  double depth = 0.0;
  double pixel_sigma = 1.0;
};

struct Keyframe {
  double stamp = 0.0;
  std::uint32_t segment = 0;
  Eigen::Isometry3d fixed_T_world = Eigen::Isometry3d::Identity();   // the segment's anchor
  Eigen::Isometry3d world_T_camera = Eigen::Isometry3d::Identity();  // the VO's pose
  std::vector<KeyframeObservation> observations;
  cv::Mat descriptors;  // one row per observation
};

// Every frame with a finite pose, and the keyframe it hangs from (-1 before the first).
struct FrameRecord {
  double stamp = 0.0;
  Eigen::Isometry3d fixed_T_camera = Eigen::Isometry3d::Identity();
  int keyframe = -1;
};

struct VoRun {
  std::string name;
  kinect_vo::CameraModel camera;
  std::vector<Keyframe> keyframes;
  std::vector<FrameRecord> frames;
  std::size_t frames_total = 0;
  double vo_cpu_ms_per_frame = 0.0;
};

struct Options {
  kinect_vo::VoConfig config = kinect_vo::VoConfig::defaults();
  std::vector<int> windows{5, 8, 12};
  int fixed = 1;
  double keyframe_distance = 0.20, keyframe_angle_deg = 15.0;
  int iterations = 10, min_observations = 2;
  bool match = true;          // guided matching of each new keyframe against the window's landmarks
  double match_radius = 8.0;  // [px]
  int match_distance = -1;    // [bits]; < 0: the configuration's matching distance
  double prior_sigma_t = 0.0, prior_sigma_r_deg = 0.0;  // VO priors between consecutive keyframes (0: none)
  double depth_sigma_factor = 1.0;                      // the adjustment's depth sigma against the VO's
  bool from_truth = false;  // keyframe poses replaced by the (aligned) ground truth: where the measurements pull
  long max_frames = -1;
  std::string out_dir;
  bool verbose = false;
  std::vector<std::string> datasets;
};

std::string runVo(const std::string& dir, const Options& opt, VoRun& run) {
  kinect_vo::TumDataset dataset;
  const std::string problem = dataset.open(dir);
  if (!problem.empty()) return problem;
  run.name = dataset.info().name.empty() ? dir : dataset.info().name;
  kinect_vo::VoConfig config = opt.config;
  config.backend.enabled = false;  // measured here on its own, independent of the back-end's integration
  kinect_vo::TrackerParams params;
  params.restart_when_stamps_go_back = false;  // as kinect_vo_offline: the dataset's order is the truth
  kinect_vo::Tracker tracker(config, params);
  kinect_vo::FeatureFrontend frontend(config);
  frontend.warmUp();
  const double orb_scale = config.features.orb_scale;
  const double max_angle = opt.keyframe_angle_deg * M_PI / 180.0;

  // Slot generations: a culled landmark's slot is reused by an unrelated new one.
  std::vector<std::int64_t> generation;
  auto key = [&](int slot) { return (generation[slot] << 32) | slot; };
  std::size_t last_pose_count = 0;
  std::uint32_t last_segment = tracker.segment();
  int current_keyframe = -1;
  double vo_cpu = 0.0;
  const std::size_t frames =
      opt.max_frames >= 0 ? std::min<std::size_t>(dataset.size(), opt.max_frames) : dataset.size();
  for (std::size_t i = 0; i < frames; ++i) {
    kinect_vo::RgbdFrame frame;
    if (!dataset.load(i, frame).empty()) continue;
    kinect_vo::FrameFeatures features;
    const double cpu_start = threadCpuMs();
    frontend.process(frame, features);
    const kinect_vo::TrackedFrame tracked = tracker.track(features);
    vo_cpu += threadCpuMs() - cpu_start;
    ++run.frames_total;
    if (features.camera.fx > 0) run.camera = features.camera;
    const kinect_vo::LandmarkMap& map = tracker.map();
    if (tracker.segment() != last_segment || map.poseCount() < last_pose_count) {
      // A restart: a new world and a new map. The window starts over (no window spans two segments).
      last_segment = tracker.segment();
      last_pose_count = 0;
      current_keyframe = -1;
    }
    const bool integrated =
        map.poseCount() > last_pose_count && (tracked.result.state == kinect_vo::TrackingState::kTracking ||
                                              tracked.result.state == kinect_vo::TrackingState::kRecovered);
    if (map.poseCount() > last_pose_count) {
      // New landmarks of this pose (one observation, made by it) may sit in a reused slot: a new generation.
      const int index = static_cast<int>(map.poseCount()) - 1;
      const kinect_vo::PoseRecord& pose = map.poses().back();
      if (generation.size() < map.landmarks().size()) generation.resize(map.landmarks().size(), 0);
      for (int id : pose.landmark_ids) {
        const kinect_vo::Landmark& landmark = map.landmarks()[id];
        if (landmark.observations == 1 && landmark.last_frame == index) ++generation[id];
      }
      last_pose_count = map.poseCount();
    }
    if (integrated) {
      const kinect_vo::PoseRecord& pose = map.poses().back();
      bool new_keyframe = current_keyframe < 0;
      if (!new_keyframe) {
        const Keyframe& last = run.keyframes[current_keyframe];
        const Eigen::Isometry3d delta = last.world_T_camera.inverse() * pose.world_T_camera;
        new_keyframe =
            delta.translation().norm() > opt.keyframe_distance || Eigen::AngleAxisd(delta.linear()).angle() > max_angle;
      }
      if (new_keyframe && pose.landmark_ids.size() == features.features.points.size()) {
        Keyframe k;
        k.stamp = features.stamp;
        k.segment = tracker.segment();
        k.fixed_T_world = tracker.anchor();
        k.world_T_camera = pose.world_T_camera;
        const kinect_vo::FeatureSet& set = features.features;
        for (std::size_t f = 0; f < set.points.size(); ++f) {
          const Eigen::Vector3f& p = set.points[f];
          KeyframeObservation o;
          o.landmark_key = key(pose.landmark_ids[f]);
          o.pixel = Eigen::Vector2d(features.camera.fx * p.x() / p.z() + features.camera.cx,
                                    features.camera.fy * p.y() / p.z() + features.camera.cy);
          o.depth = p.z();
          o.pixel_sigma = config.refine.pixel_sigma * std::pow(orb_scale, std::max(0, set.keypoints[f].octave));
          k.observations.push_back(o);
        }
        k.descriptors = set.descriptors.rowRange(0, static_cast<int>(set.points.size())).clone();
        if (opt.verbose) {
          int fresh = 0, shared_previous = 0;
          for (int id : pose.landmark_ids) fresh += map.landmarks()[id].observations == 1;
          if (!run.keyframes.empty()) {
            std::vector<std::int64_t> previous;
            for (const KeyframeObservation& o : run.keyframes.back().observations) previous.push_back(o.landmark_key);
            std::sort(previous.begin(), previous.end());
            for (const KeyframeObservation& o : k.observations)
              shared_previous += std::binary_search(previous.begin(), previous.end(), o.landmark_key);
          }
          std::fprintf(stderr,
                       "frame %zu keyframe %zu: %zu features, %d new landmarks, %d inliers, %d shared with the "
                       "previous keyframe\n",
                       i, run.keyframes.size(), pose.landmark_ids.size(), fresh, tracked.result.inliers,
                       shared_previous);
        }
        run.keyframes.push_back(std::move(k));
        current_keyframe = static_cast<int>(run.keyframes.size()) - 1;
      }
    }
    if (tracked.finite) run.frames.push_back({features.stamp, tracked.fixed_T_camera, current_keyframe});
  }
  run.vo_cpu_ms_per_frame = run.frames_total ? vo_cpu / run.frames_total : 0.0;
  return std::string();
}

struct BaRun {
  int window = 0;
  std::vector<Eigen::Isometry3d> world_T_keyframe;  // after each keyframe's last window
  std::vector<double> cpu_ms;
  std::vector<double> landmarks, observations, iterations, associate_ms, matched;
  int refused = 0;
  std::string first_refusal;
};

// The sliding window: at each new keyframe, the newest `window` keyframes of its segment. A new keyframe enters
// at the VO's motion from the previous keyframe applied to that one's adjusted pose; a landmark enters where the
// first keyframe that sees it puts it, and keeps what each adjustment makes of it.
BaRun slidingBundle(const VoRun& run, int window, const Options& opt) {
  BaRun out;
  out.window = window;
  std::map<std::int64_t, Eigen::Vector3d> landmarks;
  std::map<std::int64_t, std::int64_t> alias;  // VO landmark -> the window landmark it was matched to
  std::vector<std::vector<std::int64_t>> keys(run.keyframes.size());  // per keyframe observation: its landmark
  kinect_vo::BundleParams params;
  params.depth_sigma_at_1m = opt.config.refine.depth_sigma_at_1m * opt.depth_sigma_factor;
  params.huber = opt.config.refine.huber;
  params.max_iterations = opt.iterations;
  params.min_observations = opt.min_observations;
  std::size_t segment_start = 0;
  for (std::size_t n = 0; n < run.keyframes.size(); ++n) {
    const Keyframe& k = run.keyframes[n];
    if (n > 0 && k.segment != run.keyframes[n - 1].segment) {
      segment_start = n;
      landmarks.clear();
      alias.clear();
    }
    if (n == segment_start) {
      out.world_T_keyframe.push_back(k.world_T_camera);
    } else {
      const Keyframe& previous = run.keyframes[n - 1];
      out.world_T_keyframe.push_back(out.world_T_keyframe[n - 1] * previous.world_T_camera.inverse() *
                                     k.world_T_camera);
    }
    const std::size_t first = std::max<std::size_t>(
        segment_start, n + 1 >= static_cast<std::size_t>(window) ? n + 1 - static_cast<std::size_t>(window) : 0);
    // Which landmark each observation is: the VO's (through what earlier matching merged it into) ...
    const double associate_start = threadCpuMs();
    std::vector<std::int64_t>& keys_n = keys[n];
    keys_n.clear();
    std::set<std::int64_t> seen_here;
    for (const KeyframeObservation& o : k.observations) {
      auto a = alias.find(o.landmark_key);
      keys_n.push_back(a == alias.end() ? o.landmark_key : a->second);
      seen_here.insert(keys_n.back());
    }
    // ... or, for a feature the VO made a new landmark of, a landmark of the window it matches by descriptor near
    // where that landmark projects (the VO's ids fragment: each frame makes new landmarks of what it did not
    // match as an inlier, so the same corner is several landmarks a few keyframes apart).
    int matched = 0;
    if (opt.match && n > first) {
      std::map<std::int64_t, std::pair<std::size_t, int>> latest;  // window landmark -> (keyframe, row)
      for (std::size_t w = first; w < n; ++w)
        for (std::size_t r = 0; r < keys[w].size(); ++r)
          if (!seen_here.count(keys[w][r])) latest[keys[w][r]] = {w, static_cast<int>(r)};
      std::vector<int> query_rows;
      std::vector<Eigen::Vector2f> query_pixels;
      for (std::size_t r = 0; r < keys_n.size(); ++r)
        if (!landmarks.count(keys_n[r])) {
          query_rows.push_back(static_cast<int>(r));
          query_pixels.push_back(k.observations[r].pixel.cast<float>());
        }
      if (!query_rows.empty() && !latest.empty()) {
        cv::Mat query(static_cast<int>(query_rows.size()), k.descriptors.cols, k.descriptors.type());
        for (std::size_t q = 0; q < query_rows.size(); ++q)
          k.descriptors.row(query_rows[q]).copyTo(query.row(static_cast<int>(q)));
        cv::Mat train(static_cast<int>(latest.size()), k.descriptors.cols, k.descriptors.type());
        std::vector<Eigen::Vector2f> projected;
        std::vector<std::int64_t> train_keys;
        std::vector<double> predicted_depth;
        const Eigen::Isometry3d camera_T_world = out.world_T_keyframe[n].inverse();
        for (const auto& entry : latest) {
          run.keyframes[entry.second.first]
              .descriptors.row(entry.second.second)
              .copyTo(train.row(static_cast<int>(train_keys.size())));
          train_keys.push_back(entry.first);
          const Eigen::Vector3d p = camera_T_world * landmarks[entry.first];
          predicted_depth.push_back(p.z());
          const float nan = std::numeric_limits<float>::quiet_NaN();
          projected.push_back(p.z() > 0.1
                                  ? Eigen::Vector2f(static_cast<float>(run.camera.fx * p.x() / p.z() + run.camera.cx),
                                                    static_cast<float>(run.camera.fy * p.y() / p.z() + run.camera.cy))
                                  : Eigen::Vector2f(nan, nan));
        }
        std::vector<kinect_vo::DescriptorMatch> matches;
        const int max_distance = opt.match_distance >= 0 ? opt.match_distance : opt.config.effectiveMaxDistance();
        kinect_vo::matchDescriptorsGuided(query, query_pixels, train, projected, opt.match_radius, max_distance,
                                          matches);
        for (const kinect_vo::DescriptorMatch& m : matches) {
          const int row = query_rows[m.query];
          const double depth = k.observations[row].depth;
          // The depth must agree too (3 sigma of the Kinect's noise and 2 cm for the pose's own error).
          if (std::abs(predicted_depth[m.train] - depth) >
              3.0 * opt.config.refine.depth_sigma_at_1m * depth * depth + 0.02)
            continue;
          alias[k.observations[row].landmark_key] = train_keys[m.train];
          keys_n[row] = train_keys[m.train];
          ++matched;
        }
      }
    }
    for (std::size_t r = 0; r < keys_n.size(); ++r) {
      if (landmarks.count(keys_n[r])) continue;
      const KeyframeObservation& o = k.observations[r];
      const Eigen::Vector3d camera((o.pixel.x() - run.camera.cx) / run.camera.fx * o.depth,
                                   (o.pixel.y() - run.camera.cy) / run.camera.fy * o.depth, o.depth);
      landmarks[keys_n[r]] = out.world_T_keyframe[n] * camera;
    }
    const double associate_ms = threadCpuMs() - associate_start;
    if (n + 1 - first < 2) continue;
    if (opt.verbose)
      std::fprintf(stderr, "keyframe %zu: %d observations matched to the window's landmarks\n", n, matched);
    kinect_vo::BundleProblem problem;
    problem.camera = run.camera;
    std::map<std::int64_t, int> index;
    std::vector<std::int64_t> problem_keys;
    for (std::size_t w = first; w <= n; ++w) {
      problem.world_T_keyframe.push_back(out.world_T_keyframe[w]);
      problem.fixed.push_back(w - first < static_cast<std::size_t>(std::max(1, opt.fixed)));
      for (std::size_t r = 0; r < run.keyframes[w].observations.size(); ++r) {
        const KeyframeObservation& o = run.keyframes[w].observations[r];
        const std::int64_t landmark_key = keys[w][r];
        auto it = index.find(landmark_key);
        if (it == index.end()) {
          it = index.emplace(landmark_key, static_cast<int>(problem_keys.size())).first;
          problem_keys.push_back(landmark_key);
          problem.landmarks.push_back(landmarks[landmark_key]);
        }
        kinect_vo::BundleObservation b;
        b.keyframe = static_cast<int>(w - first);
        b.landmark = it->second;
        b.pixel = o.pixel;
        b.depth = o.depth;
        b.pixel_sigma = o.pixel_sigma;
        problem.observations.push_back(b);
      }
    }
    if (opt.prior_sigma_t > 0.0 && opt.prior_sigma_r_deg > 0.0)
      for (std::size_t w = first + 1; w <= n; ++w) {
        kinect_vo::BundlePosePrior prior;
        prior.from = static_cast<int>(w - 1 - first);
        prior.to = static_cast<int>(w - first);
        prior.from_T_to = run.keyframes[w - 1].world_T_camera.inverse() * run.keyframes[w].world_T_camera;
        prior.sigma_translation = opt.prior_sigma_t;
        prior.sigma_rotation = opt.prior_sigma_r_deg * M_PI / 180.0;
        problem.priors.push_back(prior);
      }
    const double cpu_start = threadCpuMs();
    const kinect_vo::BundleReport report = kinect_vo::adjustBundle(problem, params);
    const double cpu = threadCpuMs() - cpu_start;
    if (opt.verbose)
      std::fprintf(stderr, "keyframe %zu window %zu..%zu: %s cost/obs %.2f -> %.2f landmarks %zu obs %zu\n", n, first,
                   n, report.usable ? "ok" : report.message.c_str(),
                   report.initial_cost / std::max<std::size_t>(1, report.observations_used),
                   report.final_cost / std::max<std::size_t>(1, report.observations_used), report.landmarks_used,
                   report.observations_used);
    if (!report.usable) {
      if (out.refused++ == 0) out.first_refusal = report.message;
      continue;
    }
    out.cpu_ms.push_back(cpu);
    out.associate_ms.push_back(associate_ms);
    out.matched.push_back(matched);
    out.landmarks.push_back(static_cast<double>(report.landmarks_used));
    out.observations.push_back(static_cast<double>(report.observations_used));
    out.iterations.push_back(report.iterations);
    for (std::size_t w = first; w <= n; ++w) out.world_T_keyframe[w] = problem.world_T_keyframe[w - first];
    for (std::size_t l = 0; l < problem_keys.size(); ++l) landmarks[problem_keys[l]] = problem.landmarks[l];
  }
  return out;
}

struct Metrics {
  double ate = 0.0;         // [m] RMSE after rigid alignment
  double rpe_t = 0.0;       // [m] RMSE (keyframes: per consecutive pair; frames: per second, i.e. m/s)
  double rpe_r = 0.0;       // [deg] RMSE (likewise)
  std::size_t matched = 0;  // poses with ground truth
};

// ATE after Horn's alignment (no scale) and the RPE over the pairs `pairs` of the matched poses.
Metrics evaluate(const std::vector<double>& stamps, const std::vector<Eigen::Isometry3d>& estimate,
                 const GroundTruth& gt, bool per_second) {
  Metrics m;
  std::vector<double> t;
  std::vector<Eigen::Isometry3d> est, ref;
  for (std::size_t i = 0; i < stamps.size(); ++i) {
    Eigen::Isometry3d g;
    if (!gt.at(stamps[i], g)) continue;
    t.push_back(stamps[i]);
    est.push_back(estimate[i]);
    ref.push_back(g);
  }
  m.matched = est.size();
  if (est.size() < 3) return m;
  Eigen::Matrix3Xd a(3, est.size()), b(3, est.size());
  for (std::size_t i = 0; i < est.size(); ++i) {
    a.col(static_cast<Eigen::Index>(i)) = est[i].translation();
    b.col(static_cast<Eigen::Index>(i)) = ref[i].translation();
  }
  const Eigen::Matrix4d align = Eigen::umeyama(a, b, false);
  double sum = 0.0;
  for (std::size_t i = 0; i < est.size(); ++i)
    sum += (align.topLeftCorner<3, 3>() * a.col(static_cast<Eigen::Index>(i)) + align.topRightCorner<3, 1>() -
            b.col(static_cast<Eigen::Index>(i)))
               .squaredNorm();
  m.ate = std::sqrt(sum / est.size());
  double sum_t = 0.0, sum_r = 0.0;
  std::size_t pairs = 0;
  for (std::size_t i = 0; i + 1 < est.size(); ++i) {
    std::size_t j = i + 1;
    if (per_second) {
      while (j < est.size() && t[j] < t[i] + 1.0) ++j;
      if (j == est.size()) break;
    }
    const Eigen::Isometry3d error = (ref[i].inverse() * ref[j]).inverse() * (est[i].inverse() * est[j]);
    const double scale = per_second ? 1.0 / (t[j] - t[i]) : 1.0;
    sum_t += std::pow(error.translation().norm() * scale, 2);
    sum_r += std::pow(angleDeg(error.linear()) * scale, 2);
    ++pairs;
  }
  if (pairs > 0) {
    m.rpe_t = std::sqrt(sum_t / pairs);
    m.rpe_r = std::sqrt(sum_r / pairs);
  }
  return m;
}

std::vector<Eigen::Isometry3d> keyframesInFixed(const VoRun& run, const std::vector<Eigen::Isometry3d>& world) {
  std::vector<Eigen::Isometry3d> fixed;
  for (std::size_t n = 0; n < run.keyframes.size(); ++n) fixed.push_back(run.keyframes[n].fixed_T_world * world[n]);
  return fixed;
}

// Each frame at its keyframe's adjusted pose times the VO's motion from the keyframe (the corrected trajectory).
std::vector<Eigen::Isometry3d> framesCorrected(const VoRun& run,
                                               const std::vector<Eigen::Isometry3d>& keyframes_fixed) {
  std::vector<Eigen::Isometry3d> out;
  for (const FrameRecord& f : run.frames) {
    if (f.keyframe < 0) {
      out.push_back(f.fixed_T_camera);
      continue;
    }
    const Keyframe& k = run.keyframes[f.keyframe];
    const Eigen::Isometry3d raw_keyframe = k.fixed_T_world * k.world_T_camera;
    out.push_back(keyframes_fixed[f.keyframe] * raw_keyframe.inverse() * f.fixed_T_camera);
  }
  return out;
}

void writeTum(const std::string& path, const std::vector<double>& stamps, const std::vector<Eigen::Isometry3d>& poses) {
  std::vector<kinect_vo::TumPose> tum;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    kinect_vo::TumPose p;
    p.stamp = stamps[i];
    p.position = poses[i].translation();
    p.orientation = Eigen::Quaterniond(poses[i].linear()).normalized();
    tum.push_back(p);
  }
  std::ofstream(path) << kinect_vo::formatTumTrajectory("kinect_vo_bundle_bench keyframes", tum);
}

std::string percent(double after, double before) {
  if (!(before > 1e-9)) return "";  // --from-truth: the keyframes' own error is zero
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), " (%+.1f %%)", 100.0 * (after - before) / before);
  return buffer;
}

std::vector<int> parseList(const std::string& text) {
  std::vector<int> values;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ',')) values.push_back(std::atoi(item.c_str()));
  return values;
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << kUsage;
        std::exit(2);
      }
      return argv[++i];
    };
    if (arg == "--config") {
      const std::string name = value();
      if (!kinect_vo::VoConfig::byName(name, opt.config)) {
        const std::string error = kinect_vo::loadVoConfig(name, opt.config);
        if (!error.empty()) {
          std::cerr << "kinect_vo_bundle_bench: " << error << "\n";
          return 2;
        }
      }
    } else if (arg == "--windows") {
      opt.windows = parseList(value());
    } else if (arg == "--fixed") {
      opt.fixed = std::atoi(value().c_str());
    } else if (arg == "--keyframe-distance") {
      opt.keyframe_distance = std::atof(value().c_str());
    } else if (arg == "--keyframe-angle") {
      opt.keyframe_angle_deg = std::atof(value().c_str());
    } else if (arg == "--iterations") {
      opt.iterations = std::atoi(value().c_str());
    } else if (arg == "--min-observations") {
      opt.min_observations = std::atoi(value().c_str());
    } else if (arg == "--max-frames") {
      opt.max_frames = std::atol(value().c_str());
    } else if (arg == "--out") {
      opt.out_dir = value();
    } else if (arg == "--no-match") {
      opt.match = false;
    } else if (arg == "--match-radius") {
      opt.match_radius = std::atof(value().c_str());
    } else if (arg == "--match-distance") {
      opt.match_distance = std::atoi(value().c_str());
    } else if (arg == "--prior") {
      const std::string text = value();
      if (std::sscanf(text.c_str(), "%lf,%lf", &opt.prior_sigma_t, &opt.prior_sigma_r_deg) != 2) {
        std::cerr << kUsage;
        return 2;
      }
    } else if (arg == "--depth-sigma-factor") {
      opt.depth_sigma_factor = std::atof(value().c_str());
    } else if (arg == "--from-truth") {
      opt.from_truth = true;
    } else if (arg == "--verbose") {
      opt.verbose = true;
    } else if (arg == "-h" || arg == "--help") {
      std::cout << kUsage;
      return 0;
    } else if (!arg.empty() && arg[0] == '-') {
      std::cerr << "kinect_vo_bundle_bench: unknown option " << arg << "\n" << kUsage;
      return 2;
    } else {
      opt.datasets.push_back(arg);
    }
  }
  if (opt.datasets.empty() || opt.windows.empty()) {
    std::cerr << kUsage;
    return 2;
  }
  for (int w : opt.windows)
    if (w < 2 || w <= opt.fixed) {
      std::cerr << "kinect_vo_bundle_bench: a window needs at least 2 keyframes and more than --fixed\n";
      return 2;
    }

  for (const std::string& dir : opt.datasets) {
    VoRun run;
    std::string problem = runVo(dir, opt, run);
    GroundTruth gt;
    if (problem.empty()) {
      kinect_vo::TumDataset dataset;
      dataset.open(dir);
      if (dataset.info().groundtruth.empty())
        problem = dir + ": dataset.yaml names no ground truth";
      else
        problem = readGroundTruth(dir + "/" + dataset.info().groundtruth, gt);
    }
    if (!problem.empty()) {
      std::cerr << "kinect_vo_bundle_bench: " << problem << "\n";
      return 2;
    }
    if (opt.from_truth) {
      // The ground truth expressed in the VO's fixed frame (Horn's alignment over the keyframes that have it).
      std::vector<std::size_t> with_truth;
      std::vector<Eigen::Isometry3d> truth;
      for (std::size_t n = 0; n < run.keyframes.size(); ++n) {
        Eigen::Isometry3d g;
        if (!gt.at(run.keyframes[n].stamp, g)) continue;
        with_truth.push_back(n);
        truth.push_back(g);
      }
      if (with_truth.size() >= 3) {
        Eigen::Matrix3Xd a(3, with_truth.size()), b(3, with_truth.size());
        for (std::size_t i = 0; i < with_truth.size(); ++i) {
          const Keyframe& k = run.keyframes[with_truth[i]];
          a.col(static_cast<Eigen::Index>(i)) = truth[i].translation();
          b.col(static_cast<Eigen::Index>(i)) = (k.fixed_T_world * k.world_T_camera).translation();
        }
        const Eigen::Isometry3d fixed_T_truth(Eigen::umeyama(a, b, false));
        for (std::size_t i = 0; i < with_truth.size(); ++i) {
          Keyframe& k = run.keyframes[with_truth[i]];
          k.world_T_camera = k.fixed_T_world.inverse() * fixed_T_truth * truth[i];
        }
      }
    }
    if (opt.verbose)
      for (std::size_t n = 1; n < run.keyframes.size(); ++n) {
        // How well the keyframe poses explain the landmarks two consecutive keyframes share (by the VO's ids).
        const Keyframe& a = run.keyframes[n - 1];
        const Keyframe& b = run.keyframes[n];
        std::map<std::int64_t, Eigen::Vector3d> in_a;
        auto point = [&](const KeyframeObservation& o) {
          return Eigen::Vector3d((o.pixel.x() - run.camera.cx) / run.camera.fx * o.depth,
                                 (o.pixel.y() - run.camera.cy) / run.camera.fy * o.depth, o.depth);
        };
        for (const KeyframeObservation& o : a.observations) in_a[o.landmark_key] = point(o);
        std::vector<double> distances;
        const Eigen::Isometry3d a_T_b = a.world_T_camera.inverse() * b.world_T_camera;
        for (const KeyframeObservation& o : b.observations) {
          auto it = in_a.find(o.landmark_key);
          if (it != in_a.end()) distances.push_back((a_T_b * point(o) - it->second).norm());
        }
        std::fprintf(stderr, "keyframes %zu-%zu: %zu shared, 3D disagreement median %.4f m p90 %.4f m\n", n - 1, n,
                     distances.size(), kinect_vo::percentile(distances, 50), kinect_vo::percentile(distances, 90));
      }
    std::vector<double> keyframe_stamps, frame_stamps;
    for (const Keyframe& k : run.keyframes) keyframe_stamps.push_back(k.stamp);
    for (const FrameRecord& f : run.frames) frame_stamps.push_back(f.stamp);
    std::vector<Eigen::Isometry3d> raw_world;
    for (const Keyframe& k : run.keyframes) raw_world.push_back(k.world_T_camera);
    const std::vector<Eigen::Isometry3d> raw_keyframes = keyframesInFixed(run, raw_world);
    std::vector<Eigen::Isometry3d> raw_frames;
    for (const FrameRecord& f : run.frames) raw_frames.push_back(f.fixed_T_camera);
    const Metrics raw_k = evaluate(keyframe_stamps, raw_keyframes, gt, false);
    const Metrics raw_f = evaluate(frame_stamps, raw_frames, gt, true);
    double observations = 0.0;
    for (const Keyframe& k : run.keyframes) observations += k.observations.size();

    std::printf(
        "\n### %s: %zu frames, %zu keyframes (%.2f m / %.0f deg), %.0f features per keyframe, %d fixed, "
        "guided matching %s, VO priors %.3f m / %.2f deg, depth sigma x%.1f, VO %.1f ms CPU per frame\n\n",
        run.name.c_str(), run.frames_total, run.keyframes.size(), opt.keyframe_distance, opt.keyframe_angle_deg,
        run.keyframes.empty() ? 0.0 : observations / run.keyframes.size(), opt.fixed, run.vo_cpu_ms_per_frame);
    std::printf(
        "| window | keyframe ATE [m] | keyframe RPE [m] | keyframe RPE [deg] | frame ATE [m] | frame RPE [m/s] | "
        "frame RPE [deg/s] | BA runs (refused) | CPU per BA median / p90 / max [ms] | landmarks / observations "
        "(median) | iterations (median) | matched per keyframe (median) | association CPU median / p90 [ms] |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    std::printf("| VO alone | %.4f | %.4f | %.3f | %.4f | %.4f | %.3f | - | - | - | - | - | - |\n", raw_k.ate,
                raw_k.rpe_t, raw_k.rpe_r, raw_f.ate, raw_f.rpe_t, raw_f.rpe_r);
    if (!opt.out_dir.empty())
      writeTum(opt.out_dir + "/" + run.name + "_keyframes_vo.txt", keyframe_stamps, raw_keyframes);
    for (int window : opt.windows) {
      const BaRun ba = slidingBundle(run, window, opt);
      const std::vector<Eigen::Isometry3d> keyframes = keyframesInFixed(run, ba.world_T_keyframe);
      const Metrics k = evaluate(keyframe_stamps, keyframes, gt, false);
      const Metrics f = evaluate(frame_stamps, framesCorrected(run, keyframes), gt, true);
      std::printf(
          "| %d | %.4f%s | %.4f%s | %.3f%s | %.4f%s | %.4f%s | %.3f%s | %zu (%d) | %.1f / %.1f / %.1f | %.0f / %.0f | "
          "%.0f | %.0f | %.1f / %.1f |\n",
          window, k.ate, percent(k.ate, raw_k.ate).c_str(), k.rpe_t, percent(k.rpe_t, raw_k.rpe_t).c_str(), k.rpe_r,
          percent(k.rpe_r, raw_k.rpe_r).c_str(), f.ate, percent(f.ate, raw_f.ate).c_str(), f.rpe_t,
          percent(f.rpe_t, raw_f.rpe_t).c_str(), f.rpe_r, percent(f.rpe_r, raw_f.rpe_r).c_str(), ba.cpu_ms.size(),
          ba.refused, kinect_vo::percentile(ba.cpu_ms, 50), kinect_vo::percentile(ba.cpu_ms, 90),
          kinect_vo::percentile(ba.cpu_ms, 100), kinect_vo::percentile(ba.landmarks, 50),
          kinect_vo::percentile(ba.observations, 50), kinect_vo::percentile(ba.iterations, 50),
          kinect_vo::percentile(ba.matched, 50), kinect_vo::percentile(ba.associate_ms, 50),
          kinect_vo::percentile(ba.associate_ms, 90));
      if (ba.refused > 0) std::fprintf(stderr, "window %d: first refusal: %s\n", window, ba.first_refusal.c_str());
      if (!opt.out_dir.empty())
        writeTum(opt.out_dir + "/" + run.name + "_keyframes_ba" + std::to_string(window) + ".txt", keyframe_stamps,
                 keyframes);
    }
    std::fflush(stdout);
  }
  return 0;
}
