// Recall, precision and query time of loop detection by appearance (binary_vocabulary.h + loop_index.h) and of
// its geometric verification (loop_closure.h) on TUM-format sequences with ground truth, and query time on large
// databases. Prints markdown tables.
//
// Keyframes are every N-th frame; each is queried against the earlier ones (then added), as the back-end will.
// A ground-truth positive is an earlier keyframe more than --min-gap seconds older whose camera lies within
// --max-distance and --max-angle of the query's. At a threshold on the normalised score:
//   top-1 precision = queries whose best candidate is a positive / queries that return a candidate
//   top-1 recall    = queries whose best candidate is a positive / queries that have a positive
//   top-3 precision = positives among the returned candidates / returned candidates
//   top-3 recall    = queries with a positive among their (up to 3) candidates / queries that have a positive
// Verification (verifyLoop on each of the up to 3 candidates, LoopVerifyParams' defaults unless --verify-* say):
//   precision = accepted candidates that are positives / accepted candidates
//   recall    = queries with an accepted positive / queries that have a positive
//   wrong pose = accepted pairs whose measured relative pose is more than 0.1 m or 5 deg from the ground truth's
//   (a loop edge that would bend the graph; an accepted non-positive with the right pose is a usable edge)
// Verification alone on every pair of keyframes more than --min-gap apart (the negatives appearance would never
// propose included), and on every pair across two sequences (perceptual aliasing: all negatives), and a sweep of
// the acceptance gates (min_inliers, min_inlier_ratio, min_off_plane_fraction) over those pairs.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <time.h>

#include <Eigen/Geometry>

#include "kinect_vo/binary_vocabulary.h"
#include "kinect_vo/feature_frontend.h"
#include "kinect_vo/loop_closure.h"
#include "kinect_vo/loop_index.h"
#include "kinect_vo/tum_dataset.h"
#include "kinect_vo/vo_config.h"

namespace {

using Clock = std::chrono::steady_clock;

const char* const kUsage =
    "usage: kinect_vo_loop_index_bench --vocabulary FILE [--dataset DIR ...] [options]\n"
    "  --dataset DIR       TUM-format directory with ground truth (dataset.yaml's groundtruth); repeatable (pairs\n"
    "                      across sequences are the aliasing case); without it only the synthetic timing runs\n"
    "  --every N           a keyframe every N frames (default 5)\n"
    "  --min-gap S         ground-truth positives are more than S seconds apart (default 3); also the query's\n"
    "                      min_age_s\n"
    "  --max-distance M    ... within M metres (default 0.5)\n"
    "  --max-angle DEG     ... and DEG degrees (default 30)\n"
    "  --group-window S    also measure with grouping of this window (default 1.0; 0 = not)\n"
    "  --sizes A,B,...     database sizes for the timing runs (default 100,1000,10000)\n"
    "  --no-pairs          skip verification on all pairs and the gate sweep\n"
    "  --verify-min-inliers N, --verify-min-ratio R, --verify-ratio R, --verify-max-distance N,\n"
    "  --verify-min-off-plane F, --verify-min-spread M, --verify-guided-radius PX,\n"
    "  --verify-min-ransac-inliers N, --verify-information-scale F, --verify-estimate-scales,\n"
    "  --verify-max-translation M, --verify-floor T,R (covariance floor sigmas [m],[rad])\n"
    "                      override LoopVerifyParams' defaults\n"
    "  --preset NAME       front-end configuration (default default)\n";

struct GroundTruth {
  std::vector<double> stamps;
  std::vector<Eigen::Isometry3d> poses;
  // The pose nearest in time, if within 20 ms (motion capture runs at 100 Hz).
  bool at(double t, Eigen::Isometry3d& pose) const {
    const auto it = std::lower_bound(stamps.begin(), stamps.end(), t);
    std::size_t best = stamps.size();
    double best_dt = 0.02;
    for (auto c : {it, it == stamps.begin() ? it : std::prev(it)}) {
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
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix();
    pose.translation() = Eigen::Vector3d(x, y, z);
    if (!gt.stamps.empty() && t <= gt.stamps.back()) continue;
    gt.stamps.push_back(t);
    gt.poses.push_back(pose);
  }
  return gt.stamps.empty() ? path + ": no poses" : "";
}

// CPU time of this thread [ms]: on a shared machine the wall clock also counts the time other processes ran.
double threadCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(std::lround(p * (v.size() - 1))));
  return v[i];
}

struct Keyframe {
  double stamp;
  Eigen::Isometry3d pose;
  kinect_vo::BowVector bow;
  int features;
  kinect_vo::LoopKeyframe loop;  ///< what verification needs (the front-end's features of the frame)
};

// Whether a verified relative pose agrees with the ground truth's (0.1 m, 5 deg).
bool poseAgrees(const Eigen::Isometry3d& measured, const Eigen::Isometry3d& truth) {
  const Eigen::Isometry3d d = measured.inverse() * truth;
  return d.translation().norm() <= 0.1 && Eigen::AngleAxisd(d.linear()).angle() <= 5.0 * M_PI / 180.0;
}

// One pair verified with permissive gates: what the real gates are then applied to in the sweep.
struct PairRecord {
  bool positive = false;  ///< within the ground-truth criterion (never across sequences)
  bool same_sequence = true;
  bool passed = false;   ///< accepted by the permissive verification
  bool pose_ok = false;  ///< the measured pose agrees with the ground truth's
  int matches = 0, inliers = 0;
  double off_plane = 0.0, spread = 0.0;
  double error_m = 0.0, error_deg = 0.0;  ///< measured against ground-truth relative pose (same sequence)
  std::size_t query = 0, candidate = 0;
  double gt_distance = 0.0, gt_angle_deg = 0.0, measured_distance = 0.0;
  double chi2 = 0.0;  ///< the error against the ground truth whitened by the verification's information [-]  ///<
                      ///< ground-truth relative pose's size (same sequence)
  std::string reason;
};

struct Gates {
  int min_inliers;
  double min_ratio, min_off_plane, max_translation;
  bool accepts(const PairRecord& r, double min_spread) const {
    return r.passed && r.inliers >= min_inliers && r.inliers >= min_ratio * r.matches && r.off_plane >= min_off_plane &&
           r.spread >= min_spread && (!r.same_sequence || r.measured_distance <= max_translation);
  }
};

std::string pct(std::size_t a, std::size_t b) {
  if (b == 0) return "-";
  std::ostringstream s;
  s << std::fixed << std::setprecision(1) << 100.0 * a / b << " %";
  return s.str();
}

// Query time on a database of `size` keyframes made of `pool` (repeated with fresh stamps), queried with every
// vector of `queries`. Repeating real vectors keeps their word statistics but makes every inverted list as long as
// in a room seen size/pool times: the pessimistic case for the inverted file.
void timeDatabase(const std::vector<kinect_vo::BowVector>& pool, const std::vector<kinect_vo::BowVector>& queries,
                  std::size_t size, const kinect_vo::LoopQueryParams& params, const std::string& label) {
  kinect_vo::LoopIndex index;
  for (std::size_t i = 0; i < size; ++i) index.add(static_cast<std::int64_t>(i), 0.1 * i, pool[i % pool.size()]);
  std::vector<double> ms, cpu_ms;
  const double stamp = 0.1 * size + 100.0;
  std::size_t returned = 0;
  for (int repeat = 0; repeat < 3; ++repeat) {
    for (const auto& q : queries) {
      const Clock::time_point t0 = Clock::now();
      const double cpu0 = threadCpuMs();
      const auto c = index.query(q, stamp, params);
      cpu_ms.push_back(threadCpuMs() - cpu0);
      ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      returned += c.size();
    }
  }
  std::cout << "| " << label << " | " << size << " | " << std::fixed << std::setprecision(3) << percentile(ms, 0.5)
            << " | " << percentile(ms, 0.95) << " | " << percentile(ms, 1.0) << " | " << percentile(cpu_ms, 0.5)
            << " | " << percentile(cpu_ms, 0.95) << " | " << percentile(cpu_ms, 1.0) << " |\n";
  if (returned == 0) std::cout << "(no query returned a candidate)\n";
}

// The appearance index alone (the tables this bench has always printed), for one sequence.
void appearanceTables(const std::vector<Keyframe>& keyframes, const std::vector<std::set<std::size_t>>& positives,
                      std::size_t with_positive, const std::vector<double>& transform_ms,
                      const std::string& dataset_dir, int every, double min_gap, double max_distance,
                      double max_angle_deg, double group_window, const kinect_vo::LoopQueryParams& params) {
  std::cout << "dataset " << dataset_dir << ": " << keyframes.size() << " keyframes (every " << every << " frames), "
            << with_positive << " with a ground-truth revisit (> " << min_gap << " s apart, <= " << max_distance
            << " m, <= " << max_angle_deg << " deg)\n";
  std::cout << "BoW transform per keyframe: median " << std::fixed << std::setprecision(3)
            << percentile(transform_ms, 0.5) << " ms, max " << percentile(transform_ms, 1.0) << " ms\n\n";

  std::map<double, std::size_t> id_of;  // stamp -> keyframe index
  for (std::size_t i = 0; i < keyframes.size(); ++i) id_of[keyframes[i].stamp] = i;
  const std::vector<double> thresholds{0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.2};
  for (int grouping = 0; grouping < 2; ++grouping) {
    kinect_vo::LoopQueryParams p = params;
    p.group_window_s = grouping ? group_window : 0.0;
    if (grouping && group_window <= 0.0) continue;
    std::cout << (grouping ? "with grouping (window " + std::to_string(group_window) + " s)" : "without grouping")
              << "\n\n| normalised score >= | queries answered | top-1 precision | top-1 recall | top-3 precision | "
                 "top-3 recall | false top-1 on queries without revisit |\n|---|---|---|---|---|---|---|\n";
    std::vector<double> query_ms;
    std::ostringstream wrong_top1;
    wrong_top1 << std::fixed;
    for (double threshold : thresholds) {
      p.min_normalised_score = threshold;
      kinect_vo::LoopIndex index;
      std::size_t answered = 0, top1_correct = 0, returned = 0, returned_correct = 0, top3_hit = 0,
                  false_no_revisit = 0;
      for (std::size_t q = 0; q < keyframes.size(); ++q) {
        const Clock::time_point t0 = Clock::now();
        const auto candidates = index.query(keyframes[q].bow, keyframes[q].stamp, p);
        if (threshold == 0.0) query_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
        index.add(static_cast<std::int64_t>(q), keyframes[q].stamp, keyframes[q].bow);
        if (candidates.empty()) continue;
        ++answered;
        if (threshold == 0.0 && grouping == 0 && positives[q].count(id_of.at(candidates[0].stamp)) == 0) {
          // How far off a wrong best candidate is: a near miss of the 0.5 m / 30 deg criterion, or another place.
          const Eigen::Isometry3d rel = keyframes[id_of.at(candidates[0].stamp)].pose.inverse() * keyframes[q].pose;
          wrong_top1 << " " << std::setprecision(2) << rel.translation().norm() << " m/" << std::setprecision(0)
                     << Eigen::AngleAxisd(rel.linear()).angle() * 180.0 / M_PI << " deg";
        }
        bool any = false;
        for (std::size_t c = 0; c < candidates.size(); ++c) {
          const bool ok = positives[q].count(id_of.at(candidates[c].stamp)) > 0;
          if (c == 0 && ok) ++top1_correct;
          if (c == 0 && positives[q].empty()) ++false_no_revisit;
          returned++;
          if (ok) {
            returned_correct++;
            any = true;
          }
        }
        if (any) ++top3_hit;
      }
      const auto ratio = [](std::size_t a, std::size_t b) {
        return b == 0 ? std::string("-") : std::to_string(100.0 * a / b).substr(0, 5) + " %";
      };
      std::cout << "| " << std::setprecision(1) << threshold << " | " << answered << " | "
                << ratio(top1_correct, answered) << " | " << ratio(top1_correct, with_positive) << " | "
                << ratio(returned_correct, returned) << " | " << ratio(top3_hit, with_positive) << " | "
                << false_no_revisit << " |\n";
    }
    if (grouping == 0)
      std::cout << "\nwrong best candidates at threshold 0 (distance/angle to the query):" << wrong_top1.str() << "\n";
    std::cout << "\nquery per keyframe (database of up to " << keyframes.size() << "): median " << std::setprecision(3)
              << percentile(query_ms, 0.5) << " ms, max " << percentile(query_ms, 1.0) << " ms\n\n";
  }
}

// Ground truth: for every keyframe, the earlier ones that see the same place.
std::vector<std::set<std::size_t>> groundTruthPositives(const std::vector<Keyframe>& keyframes, double min_gap,
                                                        double max_distance, double max_angle_deg,
                                                        std::size_t& with_positive) {
  const double max_angle = max_angle_deg * M_PI / 180.0;
  std::vector<std::set<std::size_t>> positives(keyframes.size());
  with_positive = 0;
  for (std::size_t q = 0; q < keyframes.size(); ++q) {
    for (std::size_t j = 0; j < q; ++j) {
      if (keyframes[q].stamp - keyframes[j].stamp <= min_gap) continue;
      const Eigen::Isometry3d rel = keyframes[j].pose.inverse() * keyframes[q].pose;
      if (rel.translation().norm() <= max_distance && Eigen::AngleAxisd(rel.linear()).angle() <= max_angle)
        positives[q].insert(j);
    }
    if (!positives[q].empty()) ++with_positive;
  }
  return positives;
}

std::string loadSequence(const std::string& dataset_dir, int every, const kinect_vo::BinaryVocabulary& vocabulary,
                         const kinect_vo::VoConfig& config, std::vector<Keyframe>& keyframes,
                         std::vector<double>& transform_ms) {
  kinect_vo::TumDataset dataset;
  std::string problem = dataset.open(dataset_dir);
  GroundTruth gt;
  if (problem.empty()) {
    if (dataset.info().groundtruth.empty())
      problem = dataset_dir + ": dataset.yaml names no ground truth";
    else
      problem = readGroundTruth(dataset_dir + "/" + dataset.info().groundtruth, gt);
  }
  if (!problem.empty()) return problem;
  kinect_vo::FeatureFrontend frontend(config);
  for (std::size_t f = 0; f < dataset.size(); f += static_cast<std::size_t>(every)) {
    kinect_vo::RgbdFrame frame;
    if (!dataset.load(f, frame).empty()) continue;
    Keyframe k;
    k.stamp = frame.stamp;
    if (!gt.at(frame.stamp, k.pose)) continue;
    kinect_vo::FrameFeatures features;
    frontend.process(frame, features);
    if (!features.problem.empty()) continue;
    const Clock::time_point t0 = Clock::now();
    k.bow = vocabulary.transform(features.features.descriptors);
    transform_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    k.features = features.features.descriptors.rows;
    k.loop.id = static_cast<std::int64_t>(keyframes.size());
    k.loop.stamp = frame.stamp;
    k.loop.camera = features.camera;
    k.loop.features = features.features;
    k.loop.world_T_camera = k.pose;
    keyframes.push_back(std::move(k));
  }
  return keyframes.empty() ? dataset_dir + ": no keyframe with features and ground truth" : "";
}

// The appearance index's candidates, then verifyLoop on each: precision and recall before and after.
void verificationTables(const std::vector<Keyframe>& keyframes, const std::vector<std::set<std::size_t>>& positives,
                        std::size_t with_positive, const kinect_vo::LoopQueryParams& params,
                        const kinect_vo::LoopVerifyParams& verify) {
  std::map<double, std::size_t> id_of;
  for (std::size_t i = 0; i < keyframes.size(); ++i) id_of[keyframes[i].stamp] = i;
  std::cout << "appearance candidates (top 3), then verification (min_inliers " << verify.min_inliers
            << ", min_inlier_ratio " << verify.min_inlier_ratio << ", ratio " << verify.ratio << ", max_distance "
            << verify.max_distance << ", max_translation " << verify.max_translation << " m, guided_radius "
            << verify.guided_radius << " px, min_off_plane_fraction " << verify.min_off_plane_fraction
            << ", min_spread " << verify.min_spread << " m)\n\n"
            << "| normalised score >= | candidates | precision before | recall before | accepted | precision after "
               "| recall after | accepted non-positive (right pose) | accepted wrong pose |\n"
               "|---|---|---|---|---|---|---|---|---|\n";
  std::vector<double> verify_cpu_ms;
  for (double threshold : {0.0, 0.3, 0.6}) {
    kinect_vo::LoopQueryParams p = params;
    p.min_normalised_score = threshold;
    kinect_vo::LoopIndex index;
    std::size_t returned = 0, returned_correct = 0, hit_before = 0, accepted = 0, accepted_correct = 0, hit_after = 0,
                non_positive_right = 0, wrong_pose = 0;
    for (std::size_t q = 0; q < keyframes.size(); ++q) {
      const auto candidates = index.query(keyframes[q].bow, keyframes[q].stamp, p);
      index.add(static_cast<std::int64_t>(q), keyframes[q].stamp, keyframes[q].bow);
      bool any_before = false, any_after = false;
      for (const auto& c : candidates) {
        const std::size_t j = id_of.at(c.stamp);
        const bool ok = positives[q].count(j) > 0;
        ++returned;
        returned_correct += ok;
        any_before |= ok;
        const double cpu0 = threadCpuMs();
        const kinect_vo::LoopVerification v = kinect_vo::verifyLoop(keyframes[q].loop, keyframes[j].loop, verify);
        if (threshold == 0.0) verify_cpu_ms.push_back(threadCpuMs() - cpu0);
        if (!v.accepted) continue;
        ++accepted;
        accepted_correct += ok;
        any_after |= ok;
        const bool agrees = poseAgrees(v.candidate_T_query, keyframes[j].pose.inverse() * keyframes[q].pose);
        if (!agrees) ++wrong_pose;
        if (!ok && agrees) ++non_positive_right;
      }
      hit_before += any_before;
      hit_after += any_after;
    }
    std::cout << "| " << std::fixed << std::setprecision(1) << threshold << " | " << returned << " | "
              << pct(returned_correct, returned) << " | " << pct(hit_before, with_positive) << " | " << accepted
              << " | " << pct(accepted_correct, accepted) << " | " << pct(hit_after, with_positive) << " | "
              << non_positive_right << " | " << wrong_pose << " |\n";
  }
  std::cout << "\nverification per candidate (thread CPU): median " << std::setprecision(3)
            << percentile(verify_cpu_ms, 0.5) << " ms, p95 " << percentile(verify_cpu_ms, 0.95) << " ms, max "
            << percentile(verify_cpu_ms, 1.0) << " ms over " << verify_cpu_ms.size() << " candidates\n\n";
}

// The permissive verification of one pair, for the sweep.
PairRecord recordPair(const Keyframe& query, const Keyframe& candidate, bool positive, bool same_sequence,
                      const kinect_vo::LoopVerifyParams& permissive) {
  PairRecord r;
  r.positive = positive;
  r.same_sequence = same_sequence;
  const kinect_vo::LoopVerification v = kinect_vo::verifyLoop(query.loop, candidate.loop, permissive);
  r.passed = v.accepted;
  r.reason = v.reason.substr(0, v.reason.find_first_of(":(0123456789"));
  if (same_sequence) {
    const Eigen::Isometry3d rel = candidate.pose.inverse() * query.pose;
    r.gt_distance = rel.translation().norm();
    r.gt_angle_deg = Eigen::AngleAxisd(rel.linear()).angle() * 180.0 / M_PI;
  }
  r.matches = v.guided_matches > 0 ? v.guided_matches : v.matches;  // what the inlier ratio is taken of
  r.inliers = v.inliers;
  r.off_plane = v.off_plane_fraction;
  r.spread = v.inlier_extent[1];
  r.pose_ok = same_sequence && v.accepted && poseAgrees(v.candidate_T_query, candidate.pose.inverse() * query.pose);
  if (same_sequence && v.accepted) {
    const Eigen::Isometry3d d = v.candidate_T_query.inverse() * (candidate.pose.inverse() * query.pose);
    r.error_m = d.translation().norm();
    r.measured_distance = v.candidate_T_query.translation().norm();
    const Eigen::Isometry3d truth = candidate.pose.inverse() * query.pose;
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = truth.translation() - v.candidate_T_query.translation();
    const Eigen::AngleAxisd a(v.candidate_T_query.linear().transpose() * truth.linear());
    e.tail<3>() = a.angle() * a.axis();
    r.chi2 = e.dot(v.information * e);
    r.error_deg = Eigen::AngleAxisd(d.linear()).angle() * 180.0 / M_PI;
  }
  return r;
}

struct SequenceData {
  std::string dir;
  std::vector<Keyframe> keyframes;
  std::vector<std::set<std::size_t>> positives;
  std::size_t with_positive = 0;
};

// Verification with the given parameters on every pair of keyframes more than min_gap apart in one sequence:
// the confusion counts, and the pairs that must not pass.
void allPairsTable(const std::vector<SequenceData>& sequences, double min_gap,
                   const kinect_vo::LoopVerifyParams& verify) {
  std::cout << "verification alone on every pair more than " << min_gap << " s apart (LoopVerifyParams as above)\n\n"
            << "| pairs | sequence(s) | ground-truth positives | accepted positives (recall) | accepted non-positive "
               "(right pose) | accepted wrong pose | CPU median [ms] |\n|---|---|---|---|---|---|---|\n";
  for (std::size_t a = 0; a < sequences.size(); ++a) {
    for (std::size_t b = a; b < sequences.size(); ++b) {
      const auto& qa = sequences[a].keyframes;
      const auto& cb = sequences[b].keyframes;
      std::size_t positives = 0, tp = 0, right_np = 0, wrong = 0;
      std::vector<double> cpu;
      for (std::size_t q = 0; q < qa.size(); ++q) {
        for (std::size_t j = 0; j < cb.size(); ++j) {
          if (a == b && (j >= q || qa[q].stamp - cb[j].stamp <= min_gap)) continue;
          const bool positive = a == b && sequences[a].positives[q].count(j) > 0;
          positives += positive;
          const double cpu0 = threadCpuMs();
          const kinect_vo::LoopVerification v = kinect_vo::verifyLoop(qa[q].loop, cb[j].loop, verify);
          cpu.push_back(threadCpuMs() - cpu0);
          if (!v.accepted) continue;
          const bool agrees = a == b && poseAgrees(v.candidate_T_query, cb[j].pose.inverse() * qa[q].pose);
          if (positive) ++tp;
          if (!agrees) ++wrong;
          if (!positive && agrees) ++right_np;
        }
      }
      std::cout << "| " << cpu.size() << " | "
                << (a == b ? sequences[a].dir : sequences[a].dir + " queries x " + sequences[b].dir) << " | "
                << positives << " | " << tp << " (" << pct(tp, positives) << ") | " << right_np << " | " << wrong
                << " | " << std::fixed << std::setprecision(3) << percentile(cpu, 0.5) << " |\n";
    }
  }
  std::cout << "\n";
}

// Every pair verified once with permissive gates, then the acceptance gates swept over the records: which gates
// accept no wrong pose anywhere, and with what recall.
void gateSweep(const std::vector<SequenceData>& sequences, double min_gap, const kinect_vo::LoopVerifyParams& base) {
  kinect_vo::LoopVerifyParams permissive = base;
  permissive.min_inliers = 6;
  permissive.min_inlier_ratio = 0.0;
  permissive.min_off_plane_fraction = 0.0;
  permissive.min_spread = 0.0;
  permissive.max_translation = 0.0;
  std::vector<PairRecord> records;
  std::size_t positives = 0;
  for (std::size_t a = 0; a < sequences.size(); ++a)
    for (std::size_t b = 0; b < sequences.size(); ++b) {
      const auto& qa = sequences[a].keyframes;
      const auto& cb = sequences[b].keyframes;
      for (std::size_t q = 0; q < qa.size(); ++q)
        for (std::size_t j = 0; j < cb.size(); ++j) {
          if (a == b && (j >= q || qa[q].stamp - cb[j].stamp <= min_gap)) continue;
          const bool positive = a == b && sequences[a].positives[q].count(j) > 0;
          positives += positive;
          records.push_back(recordPair(qa[q], cb[j], positive, a == b, permissive));
          records.back().query = q;
          records.back().candidate = j;
        }
    }
  int max_wrong_inliers = 0, max_cross_inliers = 0;
  double max_wrong_ratio = 0.0;
  for (const PairRecord& r : records) {
    if (!r.passed) continue;
    if (!r.same_sequence) max_cross_inliers = std::max(max_cross_inliers, r.inliers);
    if (!r.pose_ok) {
      max_wrong_inliers = std::max(max_wrong_inliers, r.inliers);
      max_wrong_ratio = std::max(max_wrong_ratio, static_cast<double>(r.inliers) / std::max(1, r.matches));
    }
  }
  std::cout << "gate sweep over " << records.size() << " pairs (" << positives
            << " ground-truth positives; cross-sequence pairs in both directions; ratio " << base.ratio
            << ", max_distance " << base.max_distance << ", min_spread " << base.min_spread
            << " m): the most inliers of a wrong-pose pair " << max_wrong_inliers << " (inlier ratio up to "
            << std::setprecision(2) << max_wrong_ratio << "), of a cross-sequence pair " << max_cross_inliers
            << "\n\n| min_inliers | min_inlier_ratio | min_off_plane_fraction | measured translation <= [m] | accepted "
               "positives (recall) | accepted "
               "non-positive (right pose) | accepted wrong pose | accepted across sequences |\n"
               "|---|---|---|---|---|---|---|---|\n";
  int tested = 0;
  for (int mi : {12, 15, 20, 25, 30, 40, 50})
    for (double mr : {0.0, 0.5})
      for (double th : {0.0, 0.1, 0.2})
        for (double mt : {1e9, 1.0, 0.7, 0.5}) {
          const Gates g{mi, mr, th, mt};
          std::size_t tp = 0, right_np = 0, wrong = 0, cross = 0;
          for (const PairRecord& r : records) {
            if (!g.accepts(r, base.min_spread)) continue;
            if (r.positive) ++tp;
            if (!r.same_sequence)
              ++cross;
            else if (!r.pose_ok)
              ++wrong;
            else if (!r.positive)
              ++right_np;
          }
          ++tested;
          std::cout << "| " << mi << " | " << std::setprecision(1) << mr << " | " << std::setprecision(2) << th << " | "
                    << (mt > 1e8 ? std::string("-") : std::to_string(mt).substr(0, 3)) << " | " << tp << " ("
                    << pct(tp, positives) << ") | " << right_np << " | " << wrong << " | " << cross << " |\n";
        }
  std::cout << "\n"
            << tested
            << " gate settings\n\nwrong-pose pairs that pass the permissive gates with >= 15 inliers "
               "(query, candidate, inliers / matches, off-plane, error against ground truth, ground-truth distance and "
               "angle):";
  for (const PairRecord& r : records)
    if (r.passed && r.same_sequence && !r.pose_ok && r.inliers >= 15)
      std::cout << "\n  " << r.query << " " << r.candidate << " " << r.inliers << "/" << r.matches << " "
                << std::setprecision(2) << r.off_plane << " " << std::setprecision(3) << r.error_m << " m "
                << std::setprecision(1) << r.error_deg << " deg, " << std::setprecision(2) << r.gt_distance << " m "
                << std::setprecision(0) << r.gt_angle_deg << " deg (measured " << std::setprecision(2)
                << r.measured_distance << " m), chi2 " << std::setprecision(1) << r.chi2;
  std::map<std::string, int> reasons;
  std::vector<double> positive_inliers;
  for (const PairRecord& r : records)
    if (r.positive) {
      ++reasons[r.passed ? std::string("passed") : r.reason];
      positive_inliers.push_back(r.passed ? r.inliers : 0);
    }
  std::cout << "\n\nground-truth positives under the permissive gates:";
  for (const auto& [reason, count] : reasons) std::cout << "\n  " << count << " " << reason;
  std::vector<double> chi2_right;
  for (const PairRecord& r : records)
    if (r.passed && r.same_sequence && r.pose_ok && r.inliers >= base.min_inliers) chi2_right.push_back(r.chi2);
  std::cout << "\nchi2 (6 dof, expected median 5.3) of the error against ground truth under the verification's "
               "information, pairs with the right pose and >= "
            << base.min_inliers << " inliers (" << chi2_right.size() << "): median " << std::setprecision(1)
            << percentile(chi2_right, 0.5) << ", p90 " << percentile(chi2_right, 0.9);
  std::cout << "\ninliers of positives (0 if refused): median " << percentile(positive_inliers, 0.5) << ", p75 "
            << percentile(positive_inliers, 0.75) << ", p90 " << percentile(positive_inliers, 0.9) << "\n\n";
}

}  // namespace

int main(int argc, char** argv) {
  std::string vocabulary_path, preset = "default";
  std::vector<std::string> dataset_dirs;
  int every = 5;
  double min_gap = 3.0, max_distance = 0.5, max_angle_deg = 30.0, group_window = 1.0;
  std::vector<std::size_t> sizes{100, 1000, 10000};
  bool pairs = true;
  kinect_vo::LoopVerifyParams verify;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool v = i + 1 < argc;
    if (a == "-h" || a == "--help") {
      std::cout << kUsage;
      return 0;
    } else if (a == "--vocabulary" && v) {
      vocabulary_path = argv[++i];
    } else if (a == "--dataset" && v) {
      dataset_dirs.push_back(argv[++i]);
    } else if (a == "--every" && v) {
      every = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--min-gap" && v) {
      min_gap = std::atof(argv[++i]);
    } else if (a == "--max-distance" && v) {
      max_distance = std::atof(argv[++i]);
    } else if (a == "--max-angle" && v) {
      max_angle_deg = std::atof(argv[++i]);
    } else if (a == "--group-window" && v) {
      group_window = std::atof(argv[++i]);
    } else if (a == "--preset" && v) {
      preset = argv[++i];
    } else if (a == "--no-pairs") {
      pairs = false;
    } else if (a == "--verify-min-inliers" && v) {
      verify.min_inliers = std::atoi(argv[++i]);
    } else if (a == "--verify-min-ratio" && v) {
      verify.min_inlier_ratio = std::atof(argv[++i]);
    } else if (a == "--verify-ratio" && v) {
      verify.ratio = std::atof(argv[++i]);
    } else if (a == "--verify-max-distance" && v) {
      verify.max_distance = std::atoi(argv[++i]);
    } else if (a == "--verify-min-off-plane" && v) {
      verify.min_off_plane_fraction = std::atof(argv[++i]);
    } else if (a == "--verify-estimate-scales") {
      verify.refine.estimate_scales = true;
    } else if (a == "--verify-information-scale" && v) {
      verify.information_scale = std::atof(argv[++i]);
    } else if (a == "--verify-floor" && v) {  // translation [m],rotation [rad]
      const std::string value = argv[++i];
      verify.floor_translation_sigma = std::atof(value.c_str());
      verify.floor_rotation_sigma = std::atof(value.substr(value.find(',') + 1).c_str());
    } else if (a == "--verify-max-translation" && v) {
      verify.max_translation = std::atof(argv[++i]);
    } else if (a == "--verify-guided-radius" && v) {
      verify.guided_radius = std::atof(argv[++i]);
    } else if (a == "--verify-min-ransac-inliers" && v) {
      verify.min_ransac_inliers = std::atoi(argv[++i]);
    } else if (a == "--verify-min-spread" && v) {
      verify.min_spread = std::atof(argv[++i]);
    } else if (a == "--sizes" && v) {
      sizes.clear();
      std::stringstream s(argv[++i]);
      std::string item;
      while (std::getline(s, item, ','))
        sizes.push_back(static_cast<std::size_t>(std::max(1L, std::atol(item.c_str()))));
    } else {
      std::cerr << "kinect_vo_loop_index_bench: unknown option or missing value: " << a << "\n" << kUsage;
      return 2;
    }
  }
  if (vocabulary_path.empty()) {
    std::cerr << kUsage;
    return 2;
  }
  kinect_vo::BinaryVocabulary vocabulary;
  std::string problem = vocabulary.load(vocabulary_path);
  if (!problem.empty()) {
    std::cerr << "kinect_vo_loop_index_bench: " << problem << "\n";
    return 2;
  }
  kinect_vo::VoConfig config;
  if (!kinect_vo::VoConfig::byName(preset, config)) {
    std::cerr << "kinect_vo_loop_index_bench: unknown preset " << preset << "\n";
    return 2;
  }
  verify.pyramid_scale = config.features.orb_scale;
  std::cout << "vocabulary " << vocabulary_path << ": k " << vocabulary.branching() << ", L " << vocabulary.depth()
            << ", " << vocabulary.wordCount() << " words\n\n";

  kinect_vo::LoopQueryParams params;
  params.min_age_s = min_gap;
  params.max_results = 3;

  std::vector<SequenceData> sequences;
  std::vector<Keyframe> all_keyframes;  // for the timing runs
  for (const std::string& dataset_dir : dataset_dirs) {
    SequenceData sequence;
    sequence.dir = dataset_dir;
    std::vector<double> transform_ms;
    problem = loadSequence(dataset_dir, every, vocabulary, config, sequence.keyframes, transform_ms);
    if (!problem.empty()) {
      std::cerr << "kinect_vo_loop_index_bench: " << problem << "\n";
      return 2;
    }
    sequence.positives =
        groundTruthPositives(sequence.keyframes, min_gap, max_distance, max_angle_deg, sequence.with_positive);
    appearanceTables(sequence.keyframes, sequence.positives, sequence.with_positive, transform_ms, dataset_dir, every,
                     min_gap, max_distance, max_angle_deg, group_window, params);
    verificationTables(sequence.keyframes, sequence.positives, sequence.with_positive, params, verify);
    all_keyframes.insert(all_keyframes.end(), sequence.keyframes.begin(), sequence.keyframes.end());
    sequences.push_back(std::move(sequence));
  }
  if (pairs && !sequences.empty()) {
    allPairsTable(sequences, min_gap, verify);
    gateSweep(sequences, min_gap, verify);
  }
  const std::vector<Keyframe>& keyframes = all_keyframes;
  // Timing on large databases.
  std::vector<kinect_vo::BowVector> real;
  for (const auto& k : keyframes)
    if (!k.bow.empty()) real.push_back(k.bow);
  std::vector<kinect_vo::BowVector> random_vectors;
  {
    // Random descriptors spread over the words almost evenly: short inverted lists, the optimistic case.
    std::mt19937 rng(7);
    for (int i = 0; i < 200; ++i) {
      cv::Mat d(500, kinect_vo::kVocabularyDescriptorBytes, CV_8UC1);
      for (int r = 0; r < d.rows; ++r)
        for (int c = 0; c < d.cols; ++c) d.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(rng());
      random_vectors.push_back(vocabulary.transform(d));
    }
  }
  kinect_vo::LoopQueryParams timing = params;
  timing.min_age_s = 0.0;
  timing.min_predecessor_score = 0.0;
  std::cout << "| database | keyframes | query median [ms] | p95 [ms] | max [ms] | CPU median [ms] | CPU p95 [ms] | "
               "CPU max [ms] |\n"
               "|---|---|---|---|---|---|---|---|\n";
  for (std::size_t size : sizes) {
    if (!real.empty()) timeDatabase(real, real, size, timing, "real keyframes repeated");
    timeDatabase(random_vectors, random_vectors, size, timing, "random descriptors");
  }
  return 0;
}
