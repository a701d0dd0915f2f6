#include "kinect_vo/backend.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <deque>
#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <unordered_map>

#include <Eigen/LU>

#include "kinect_vo/binary_vocabulary.h"
#include "kinect_vo/local_bundle_adjuster.h"
#include "kinect_vo/loop_index.h"
#include "kinect_vo/tracking_types.h"

namespace kinect_vo {

namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

double threadCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

double rotationAngle(const Eigen::Matrix3d& r) { return Eigen::AngleAxisd(r).angle(); }

// The odometry's error model between two keyframes: a standard deviation per edge that grows with the distance
// moved and the angle turned, fitted to the VO's measured RPE on the development sequences (README, `default`,
// 5 seeds): fr1/rpy 0.042 m/s and 2.2 deg/s while the camera turns ~0.87 rad/s and moves ~0.06 m/s (TUM's
// figures for the sequence), 7-Scenes redkitchen 0.027 m/s and 1.25 deg/s at ~0.3 rad/s and ~0.15 m/s (its
// ground truth). Two equations per kind give the four slopes below (a rotation error moves the translation
// through the lever arm of the scene, so rotation dominates both on fr1/rpy). The floors keep a keyframe pair
// that barely moved from claiming millimetre certainty (the depth noise alone is ~3 mm at 1 m).
constexpr double kTranslationPerMetre = 0.10;   // [m/m]
constexpr double kTranslationPerRadian = 0.04;  // [m/rad]
constexpr double kRotationPerRadian = 0.04;     // [rad/rad]
constexpr double kRotationPerMetre = 0.065;     // [rad/m]
constexpr double kTranslationFloor = 0.003;     // [m]
constexpr double kRotationFloor = 0.002;        // [rad]
// The consistency gate: chi^2 with 6 degrees of freedom at 99.9 % (the same as the optimiser's rejection).
constexpr double kGateChi2 = 22.46;
// Added to the gate's variances: the loop measurement's own noise (a verified loop is good to a few mm and a
// few tenths of a degree; its information matrix from the refinement is often optimistic).
constexpr double kLoopTranslationVariance = 0.01 * 0.01;  // [m^2]
constexpr double kLoopRotationVariance = 0.01 * 0.01;     // [rad^2]

// The loop edge's information: the verification's (the refinement's Hessian, which knows only the pixel and
// depth noise) with the unmodelled errors added as a covariance floor (calibration, depth registration, rolling
// shutter: the same variances the gate allows), so that a loop never outweighs the odometry's local shape.
Information6 loopInformation(const Information6& verified) {
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  const Eigen::FullPivLU<Information6> lu(verified);
  if (lu.isInvertible()) covariance = lu.inverse();
  covariance = 0.5 * (covariance + covariance.transpose()).eval();
  covariance.topLeftCorner<3, 3>() += kLoopTranslationVariance * Eigen::Matrix3d::Identity();
  covariance.bottomRightCorner<3, 3>() += kLoopRotationVariance * Eigen::Matrix3d::Identity();
  return covariance.inverse();
}

struct EdgeSigma {
  double translation = kTranslationFloor, rotation = kRotationFloor;  // [m], [rad]
};

EdgeSigma odometrySigma(const Eigen::Isometry3d& from_T_to) {
  const double d = from_T_to.translation().norm(), a = rotationAngle(from_T_to.linear());
  EdgeSigma s;
  s.translation = std::sqrt(kTranslationFloor * kTranslationFloor + std::pow(kTranslationPerMetre * d, 2) +
                            std::pow(kTranslationPerRadian * a, 2));
  s.rotation = std::sqrt(kRotationFloor * kRotationFloor + std::pow(kRotationPerRadian * a, 2) +
                         std::pow(kRotationPerMetre * d, 2));
  return s;
}

Information6 informationOf(const EdgeSigma& s) {
  Information6 info = Information6::Zero();
  info.topLeftCorner<3, 3>() = Eigen::Matrix3d::Identity() / (s.translation * s.translation);
  info.bottomRightCorner<3, 3>() = Eigen::Matrix3d::Identity() / (s.rotation * s.rotation);
  return info;
}

}  // namespace

struct Backend::Impl {
  struct Node {
    std::int64_t id = 0;
    double stamp = 0.0;
    std::uint32_t segment = 0;
    Eigen::Isometry3d raw = Eigen::Isometry3d::Identity();
    LoopKeyframe frame;
    std::vector<int> landmark_ids;
    EdgeSigma sigma;  // of the odometry edge from the previous node (the floor for the first)
  };
  // One entry of the worker's queue: a keyframe, or a reset (processed in order with the keyframes).
  struct Job {
    bool reset = false;
    std::uint64_t generation = 0;
    KeyframeInput keyframe;
  };

  BackendParams params;
  bool inline_mode;
  Log log;
  BinaryVocabulary vocabulary;
  bool have_vocabulary = false;
  PoseGraphOptions graph_options;

  // The keyframe rule (the VO's thread).
  mutable std::mutex rule_mutex;
  bool have_last_keyframe = false;
  Eigen::Isometry3d last_keyframe = Eigen::Isometry3d::Identity();

  // The working state: only the processing thread touches it, under work_mutex.
  mutable std::mutex work_mutex;
  std::vector<Node> nodes;
  std::unordered_map<std::int64_t, int> node_of_id;
  std::vector<PoseGraphEdge> edges;  // mirror of the graph's edges (so the graph can be rebuilt)
  PoseGraph graph;
  LoopIndex index;
  std::map<int, std::size_t> record_of_edge;  // loop edge index -> its LoopRecord
  std::vector<LoopRecord> records;            // every candidate verified, in order
  double optimise_ms_now = 0.0;               // optimisation time of the keyframe being processed [ms]

  // What readers see (published after each keyframe), under publish_mutex.
  mutable std::mutex publish_mutex;
  BackendSnapshot published;
  BackendStatus status;

  // The worker.
  std::mutex queue_mutex;
  std::condition_variable queue_changed;
  std::deque<Job> queue;
  bool stopping = false, busy = false;
  std::uint64_t generation = 0;  // +1 per reset(); a job of an older generation publishes nothing
  std::thread worker;

  Impl(const BackendParams& p, bool inline_processing, Log l)
      : params(p), inline_mode(inline_processing), log(std::move(l)) {
    graph_options.threads = 1;
    if (params.vocabulary_file.empty()) {
      say(Severity::kWarning, "back-end: no vocabulary file given: loop candidates by pose only");
    } else {
      const std::string error = vocabulary.load(params.vocabulary_file);
      if (!error.empty())
        say(Severity::kWarning, "back-end: " + error + ": loop candidates by pose only");
      else
        have_vocabulary = !vocabulary.empty();
    }
    if (!inline_mode) worker = std::thread(&Impl::workerLoop, this);
  }

  ~Impl() {
    {
      std::lock_guard<std::mutex> lock(queue_mutex);
      stopping = true;
      queue.clear();
    }
    queue_changed.notify_all();
    if (worker.joinable()) worker.join();
  }

  void say(Severity severity, const std::string& text) const {
    if (log) log(severity, text);
  }

  // Lower than the VO's threads, so that the VO never waits for the back-end on a busy machine.
  void lowerPriority() {
    const pid_t tid = static_cast<pid_t>(::syscall(SYS_gettid));
    const int wanted = 15;
    errno = 0;
    if (::setpriority(PRIO_PROCESS, static_cast<id_t>(tid), wanted) != 0) {
      say(Severity::kWarning, std::string("back-end: cannot lower the worker thread's priority: ") +
                                  std::strerror(errno) + "; it runs at the VO's priority");
      return;
    }
    errno = 0;
    const int now = ::getpriority(PRIO_PROCESS, static_cast<id_t>(tid));
    if (errno != 0 || now < wanted)
      say(Severity::kWarning,
          "back-end: the worker thread's nice value is " + std::to_string(now) + ", not " + std::to_string(wanted));
  }

  void workerLoop() {
    lowerPriority();
    for (;;) {
      Job job;
      {
        std::unique_lock<std::mutex> lock(queue_mutex);
        queue_changed.wait(lock, [&] { return stopping || !queue.empty(); });
        if (stopping) return;
        job = std::move(queue.front());
        queue.pop_front();
        busy = true;
      }
      run(job);
      {
        std::lock_guard<std::mutex> lock(queue_mutex);
        busy = false;
      }
      queue_changed.notify_all();
    }
  }

  // Processes one job and never lets an exception out: on a failure the state is made consistent again (the
  // whole graph is dropped when it is not) and the back-end goes on with the next keyframe.
  void run(Job& job) {
    std::lock_guard<std::mutex> lock(work_mutex);
    const double cpu_start = threadCpuMs();
    try {
      if (job.reset)
        clearWork();
      else
        process(std::move(job.keyframe));
    } catch (...) {
      say(Severity::kError, "back-end: processing keyframe " + std::to_string(job.keyframe.frame.id) +
                                " failed: " + describeCurrentException());
      if (nodes.size() != graph.nodeCount() || edges.size() != graph.edgeCount()) {
        say(Severity::kError, "back-end: the graph is inconsistent after the failure: starting it over");
        clearWork();
      }
    }
    try {
      publish(job.generation);
    } catch (...) {
      say(Severity::kError, "back-end: publishing failed: " + describeCurrentException());
    }
    std::lock_guard<std::mutex> publish_lock(publish_mutex);
    status.cpu_ms += threadCpuMs() - cpu_start;
  }

  void clearWork() {
    nodes.clear();
    node_of_id.clear();
    edges.clear();
    graph = PoseGraph();
    index.clear();
    record_of_edge.clear();
    records.clear();
  }

  std::uint64_t currentGeneration() {
    std::lock_guard<std::mutex> lock(queue_mutex);
    return generation;
  }

  // The gate's variances of the query's pose relative to the candidate's along the odometry between them:
  // the edges' translation variances, plus each edge's rotation variance through the lever arm to the query.
  void chainVariance(int candidate, int query, double& translation, double& rotation) const {
    translation = rotation = 0.0;
    const Eigen::Vector3d q = nodes[query].raw.translation();
    for (int j = candidate + 1; j <= query; ++j) {
      const double lever = (q - nodes[j].raw.translation()).norm();
      translation += std::pow(nodes[j].sigma.translation, 2) + std::pow(nodes[j].sigma.rotation * lever, 2);
      rotation += std::pow(nodes[j].sigma.rotation, 2);
    }
  }

  void process(KeyframeInput input) {
    const Clock::time_point start = Clock::now();
    optimise_ms_now = 0.0;
    Node node;
    node.id = input.frame.id;
    node.stamp = input.frame.stamp;
    node.segment = input.segment;
    node.raw = input.frame.world_T_camera;
    node.landmark_ids = std::move(input.landmark_ids);
    node.frame = std::move(input.frame);
    if (!node.raw.matrix().allFinite()) {
      say(Severity::kWarning, "back-end: keyframe " + std::to_string(node.id) + " has no finite pose: ignored");
      return;
    }
    if (node_of_id.count(node.id)) {
      say(Severity::kWarning, "back-end: keyframe id " + std::to_string(node.id) + " given twice: ignored");
      return;
    }
    const int i = static_cast<int>(nodes.size());
    // New keyframes follow the correction: the VO's motion since the previous keyframe, from its corrected pose.
    Eigen::Isometry3d corrected = node.raw;
    PoseGraphEdge odometry;
    if (i > 0) {
      const Node& previous = nodes[i - 1];
      odometry.from = i - 1;
      odometry.to = i;
      odometry.from_T_to = previous.raw.inverse() * node.raw;
      node.sigma = odometrySigma(odometry.from_T_to);
      odometry.information = informationOf(node.sigma);
      corrected = graph.pose(i - 1) * odometry.from_T_to;
    }
    graph.addNode(corrected);
    node.frame.world_T_camera = corrected;
    if (i > 0) {
      if (graph.addEdge(odometry) < 0) throw std::runtime_error("the odometry edge was refused");
      edges.push_back(odometry);
    }
    nodes.push_back(std::move(node));
    node_of_id[nodes.back().id] = i;

    BowVector bow;
    const cv::Mat& descriptors = nodes.back().frame.features.descriptors;
    if (have_vocabulary && descriptors.type() == CV_8UC1 && descriptors.cols == kVocabularyDescriptorBytes)
      bow = vocabulary.transform(descriptors);

    if (params.local_ba) localBundleAdjustment();
    const std::vector<LoopRecord> found = closeLoops(i, bow);

    if (!bow.empty()) {
      const std::string error = index.add(nodes.back().id, nodes.back().stamp, bow);
      if (!error.empty()) say(Severity::kWarning, "back-end: loop index: " + error);
    }
    records.insert(records.end(), found.begin(), found.end());
    std::lock_guard<std::mutex> lock(publish_mutex);
    // The candidates' search and verification (the optimisation is timed on its own).
    status.last_query_ms = msSince(start) - optimise_ms_now;
    status.query_ms_total += status.last_query_ms;
  }

  // Candidates for node `i`, verified, gated and, when any was accepted, the graph optimised.
  std::vector<LoopRecord> closeLoops(int i, const BowVector& bow) {
    const Node& query = nodes[i];
    std::vector<LoopRecord> out;
    std::map<int, LoopRecord> candidates;  // node index -> record (ordered: deterministic)
    if (!bow.empty()) {
      LoopQueryParams q;
      q.max_results = static_cast<std::size_t>(std::max(0, params.loop_candidates));
      q.min_age_s = params.loop_min_age_s;
      q.min_normalised_score = params.loop_min_score;
      for (const LoopCandidate& c : index.query(bow, query.stamp, q)) {
        const auto found = node_of_id.find(c.keyframe_id);
        if (found == node_of_id.end()) continue;
        LoopRecord& r = candidates[found->second];
        r.by_appearance = true;
        r.score = c.normalised_score;
      }
    }
    // By pose: older keyframes near the new one's corrected pose, the nearest first.
    const double max_angle = params.loop_search_angle_deg * M_PI / 180.0;
    std::vector<std::pair<double, int>> near;
    for (int j = 0; j < i; ++j) {
      if (nodes[j].stamp > query.stamp - params.loop_min_age_s) continue;
      const Eigen::Isometry3d relative = graph.pose(j).inverse() * graph.pose(i);
      const double d = relative.translation().norm(), a = rotationAngle(relative.linear());
      if (d <= params.loop_search_radius && a <= max_angle)
        near.emplace_back(d / std::max(params.loop_search_radius, 1e-9) + a / std::max(max_angle, 1e-9), j);
    }
    std::sort(near.begin(), near.end());
    for (std::size_t k = 0; k < near.size() && static_cast<int>(k) < params.loop_candidates; ++k)
      candidates[near[k].second].by_pose = true;

    LoopKeyframe query_frame = query.frame;
    query_frame.world_T_camera = graph.pose(i);
    bool accepted_any = false;
    for (auto& [j, record] : candidates) {
      const Node& candidate = nodes[j];
      record.query_id = query.id;
      record.candidate_id = candidate.id;
      record.query_stamp = query.stamp;
      record.candidate_stamp = candidate.stamp;
      LoopKeyframe candidate_frame = candidate.frame;
      candidate_frame.world_T_camera = graph.pose(j);
      const LoopVerification v = verifyLoop(query_frame, candidate_frame, params.verify);
      record.inliers = v.inliers;
      record.verify_ms = v.time_ms;
      if (!v.accepted) {
        record.outcome = LoopRecord::kRejectedGeometry;
        record.reason = v.reason.empty() ? "verification failed" : v.reason;
        out.push_back(record);
        continue;
      }
      const double baseline = v.candidate_T_query.translation().norm();
      if (baseline > params.loop_max_baseline) {
        record.outcome = LoopRecord::kRejectedGeometry;
        char why[120];
        std::snprintf(why, sizeof(why), "the keyframes are %.2f m apart, beyond loop_max_baseline %.2f m", baseline,
                      params.loop_max_baseline);
        record.reason = why;
        out.push_back(record);
        continue;
      }
      // The consistency gate: where the loop puts the query against where the graph has it, in units of the
      // odometry's uncertainty between the two, so a perfect match of a look-alike place far away is refused.
      const Eigen::Isometry3d implied = graph.pose(j) * v.candidate_T_query;
      const Eigen::Isometry3d error = graph.pose(i).inverse() * implied;
      double var_t = 0.0, var_r = 0.0;
      chainVariance(j, i, var_t, var_r);
      var_t += kLoopTranslationVariance;
      var_r += kLoopRotationVariance;
      const double et = error.translation().norm(), er = rotationAngle(error.linear());
      const double d2 = et * et / var_t + er * er / var_r;
      if (!(d2 <= kGateChi2)) {
        record.outcome = LoopRecord::kRejectedConsistency;
        char why[200];
        std::snprintf(why, sizeof(why),
                      "inconsistent with the graph: %.3f m and %.2f deg off, chi2 %.1f > %.2f (odometry sigma "
                      "%.3f m, %.2f deg)",
                      et, er * 180.0 / M_PI, d2, kGateChi2, std::sqrt(var_t), std::sqrt(var_r) * 180.0 / M_PI);
        record.reason = why;
        out.push_back(record);
        continue;
      }
      PoseGraphEdge loop;
      loop.from = j;
      loop.to = i;
      loop.from_T_to = v.candidate_T_query;
      loop.information = loopInformation(v.information);
      loop.loop = true;
      const int e = graph.addEdge(loop);
      if (e < 0) {
        record.outcome = LoopRecord::kRejectedGeometry;
        record.reason = "the verified pose or information is unusable (not finite or not positive definite)";
        out.push_back(record);
        continue;
      }
      edges.push_back(loop);
      record.outcome = LoopRecord::kAccepted;
      accepted_any = true;
      record_of_edge[e] = records.size() + out.size();
      out.push_back(record);
    }
    if (accepted_any) optimise(out);
    return out;
  }

  // Optimises the graph; loop edges the optimiser's chi^2 check turns off become rejected records.
  void optimise(std::vector<LoopRecord>& pending) {
    const PoseGraphReport report = graph.optimise(graph_options);
    optimise_ms_now += report.time_ms;
    {
      std::lock_guard<std::mutex> lock(publish_mutex);
      ++status.optimisations;
      status.last_optimise_ms = report.time_ms;
      status.optimise_ms_total += report.time_ms;
    }
    if (!report.usable) say(Severity::kWarning, "back-end: optimisation not usable: " + report.message);
    const std::vector<PoseGraphEdge>& now = graph.edges();
    for (std::size_t e = 0; e < now.size(); ++e) {
      edges[e].active = now[e].active;
      if (!now[e].loop || now[e].active) continue;
      const auto r = record_of_edge.find(static_cast<int>(e));
      if (r == record_of_edge.end()) continue;
      LoopRecord& record = r->second < records.size() ? records[r->second] : pending[r->second - records.size()];
      if (record.outcome == LoopRecord::kAccepted) {
        record.outcome = LoopRecord::kRejectedConsistency;
        record.reason = "turned off by the optimisation's chi2 check";
      }
    }
  }

  // Local bundle adjustment over the newest keyframes (params.local_ba_window) of the newest segment and the
  // landmarks at least two of them observe: the refined relative poses replace those odometry edges'
  // measurements (the graph is rebuilt with them; its nodes keep their estimates).
  void localBundleAdjustment() {
    const int n = static_cast<int>(nodes.size());
    const int window = std::max(2, params.local_ba_window);
    int first = std::max(0, n - window);
    while (first < n - 1 && nodes[first].segment != nodes.back().segment) ++first;
    if (n - first < 3) return;
    BundleProblem problem;
    problem.camera = nodes.back().frame.camera;
    std::unordered_map<int, int> landmark_index;
    std::vector<int> observed_by;
    for (int k = first; k < n; ++k) {
      problem.world_T_keyframe.push_back(graph.pose(k));
      problem.fixed.push_back(k == first);
      const Node& node = nodes[k];
      const std::size_t count = std::min(node.landmark_ids.size(), node.frame.features.size());
      for (std::size_t f = 0; f < count; ++f) {
        const int id = node.landmark_ids[f];
        if (id < 0) continue;
        const Eigen::Vector3d p = node.frame.features.points[f].cast<double>();
        if (!(p.z() > 0.0) || !p.allFinite()) continue;
        auto [it, inserted] = landmark_index.emplace(id, static_cast<int>(problem.landmarks.size()));
        if (inserted) problem.landmarks.push_back(graph.pose(k) * p);
        BundleObservation o;
        o.keyframe = k - first;
        o.landmark = it->second;
        const cv::Point2f& px = node.frame.features.keypoints[f].pt;
        o.pixel = Eigen::Vector2d(px.x, px.y);
        o.depth = p.z();
        o.pixel_sigma = std::max(1.0f, node.frame.features.keypoints[f].size / 31.0f);
        problem.observations.push_back(o);
      }
    }
    const BundleReport report = adjustBundle(problem);
    if (!report.usable) return;
    // The refined relative poses become the odometry edges' measurements inside the window.
    bool changed = false;
    for (std::size_t e = 0; e < edges.size(); ++e) {
      PoseGraphEdge& edge = edges[e];
      if (edge.loop || edge.from < first || edge.to != edge.from + 1) continue;
      const Eigen::Isometry3d refined =
          problem.world_T_keyframe[edge.from - first].inverse() * problem.world_T_keyframe[edge.to - first];
      if (!refined.matrix().allFinite()) continue;
      edge.from_T_to = refined;
      changed = true;
    }
    if (!changed) return;
    PoseGraph rebuilt;
    for (int k = 0; k < n; ++k) rebuilt.addNode(k < first ? graph.pose(k) : problem.world_T_keyframe[k - first]);
    for (const PoseGraphEdge& edge : edges)
      if (rebuilt.addEdge(edge) < 0) throw std::runtime_error("an edge was refused when rebuilding the graph");
    graph = std::move(rebuilt);
  }

  // True when a keyframe both snapshots hold has a different corrected pose, or `after` dropped keyframes: the
  // corrected poses changed. A new keyframe alone does not count: it only extends the graph at the correction,
  // and a revision makes the map server rebuild the whole OctoMap.
  static bool posesMoved(const BackendSnapshot& before, const BackendSnapshot& after) {
    constexpr double kTranslation = 1e-6, kRotation = 1e-6;  // [m], [rad]: below rounding in the messages
    if (after.ids.size() < before.ids.size()) return true;
    for (std::size_t k = 0; k < before.ids.size(); ++k) {
      if (after.ids[k] != before.ids[k]) return true;
      const Eigen::Isometry3d delta = before.corrected[k].inverse() * after.corrected[k];
      if (delta.translation().norm() > kTranslation || Eigen::AngleAxisd(delta.linear()).angle() > kRotation)
        return true;
    }
    return false;
  }

  void publish(std::uint64_t job_generation) {
    if (job_generation != currentGeneration()) return;  // a reset came meanwhile: it publishes the empty state
    BackendSnapshot s;
    s.ids.reserve(nodes.size());
    for (std::size_t k = 0; k < nodes.size(); ++k) {
      s.ids.push_back(nodes[k].id);
      s.stamps.push_back(nodes[k].stamp);
      s.raw.push_back(nodes[k].raw);
      s.corrected.push_back(graph.pose(static_cast<int>(k)));
    }
    std::size_t accepted = 0;
    for (const PoseGraphEdge& e : graph.edges())
      if (e.loop && e.active) {
        s.loops.emplace_back(nodes[e.from].id, nodes[e.to].id);
        ++accepted;
      }
    if (!nodes.empty()) s.correction = s.corrected.back() * s.raw.back().inverse();
    std::lock_guard<std::mutex> lock(publish_mutex);
    // Checked again under the lock: a reset between the first check and here must not be overwritten by the old
    // graph (resetPublished takes this lock; nothing takes queue_mutex and then publish_mutex).
    if (job_generation != currentGeneration()) return;
    s.revision = posesMoved(published, s) ? ++status.revision : status.revision;
    status.keyframes = nodes.size();
    status.loops_found = records.size();
    status.loops_accepted = accepted;
    status.loops_rejected = records.size() - std::min(records.size(), accepted);
    published = std::move(s);
  }

  void resetPublished() {
    std::lock_guard<std::mutex> lock(publish_mutex);
    const std::uint64_t revision = status.revision + 1;
    published = BackendSnapshot();
    published.revision = revision;
    status = BackendStatus();
    status.revision = revision;
  }
};

Backend::Backend(const BackendParams& params, bool inline_mode, Log log)
    : impl_(new Impl(params, inline_mode, std::move(log))) {}

Backend::~Backend() = default;

bool Backend::wantsKeyframe(const Eigen::Isometry3d& fixed_T_camera) const {
  if (!fixed_T_camera.matrix().allFinite()) return false;
  std::lock_guard<std::mutex> lock(impl_->rule_mutex);
  if (!impl_->have_last_keyframe) return true;
  const Eigen::Isometry3d relative = impl_->last_keyframe.inverse() * fixed_T_camera;
  return relative.translation().norm() >= impl_->params.keyframe_distance ||
         rotationAngle(relative.linear()) >= impl_->params.keyframe_angle_deg * M_PI / 180.0;
}

void Backend::addKeyframe(KeyframeInput keyframe) {
  try {
    {
      std::lock_guard<std::mutex> lock(impl_->rule_mutex);
      impl_->have_last_keyframe = true;
      impl_->last_keyframe = keyframe.frame.world_T_camera;
    }
    Impl::Job job;
    job.keyframe = std::move(keyframe);
    if (impl_->inline_mode) {
      job.generation = impl_->currentGeneration();
      impl_->run(job);
      return;
    }
    {
      std::lock_guard<std::mutex> lock(impl_->queue_mutex);
      job.generation = impl_->generation;
      impl_->queue.push_back(std::move(job));
    }
    impl_->queue_changed.notify_all();
  } catch (...) {
    impl_->say(Severity::kError, "back-end: cannot take keyframe: " + describeCurrentException());
  }
}

void Backend::reset() {
  {
    std::lock_guard<std::mutex> lock(impl_->rule_mutex);
    impl_->have_last_keyframe = false;
  }
  Impl::Job job;
  job.reset = true;
  {
    std::lock_guard<std::mutex> lock(impl_->queue_mutex);
    job.generation = ++impl_->generation;
    impl_->queue.clear();
    if (!impl_->inline_mode) impl_->queue.push_back(job);
  }
  impl_->resetPublished();
  if (impl_->inline_mode)
    impl_->run(job);
  else
    impl_->queue_changed.notify_all();
}

void Backend::finish() {
  if (impl_->inline_mode) return;
  std::unique_lock<std::mutex> lock(impl_->queue_mutex);
  impl_->queue_changed.wait(lock, [&] { return impl_->stopping || (impl_->queue.empty() && !impl_->busy); });
}

BackendSnapshot Backend::snapshot() const {
  std::lock_guard<std::mutex> lock(impl_->publish_mutex);
  return impl_->published;
}

BackendStatus Backend::status() const {
  BackendStatus s;
  {
    std::lock_guard<std::mutex> lock(impl_->publish_mutex);
    s = impl_->status;
  }
  std::lock_guard<std::mutex> lock(impl_->queue_mutex);
  s.queued = impl_->queue.size() + (impl_->busy ? 1 : 0);
  return s;
}

std::vector<LoopRecord> Backend::loops() const {
  std::lock_guard<std::mutex> lock(impl_->work_mutex);
  return impl_->records;
}

Eigen::Isometry3d Backend::correctionAt(std::int64_t keyframe_id) const {
  std::lock_guard<std::mutex> lock(impl_->publish_mutex);
  const BackendSnapshot& s = impl_->published;
  // Ids increase along the keyframes: a binary search; a keyframe not processed yet takes the newest correction
  // (the worker will place it there).
  const auto it = std::lower_bound(s.ids.begin(), s.ids.end(), keyframe_id);
  if (it == s.ids.end() || *it != keyframe_id) return s.correction;
  const std::size_t k = static_cast<std::size_t>(it - s.ids.begin());
  return s.corrected[k] * s.raw[k].inverse();
}

std::string Backend::poseGraphG2o() const {
  std::lock_guard<std::mutex> lock(impl_->work_mutex);
  return impl_->graph.toG2o();
}

std::string Backend::landmarkReferences() const {
  std::lock_guard<std::mutex> lock(impl_->work_mutex);
  std::ostringstream out;
  out << "# kinect_vo back-end: per keyframe (node i of pose_graph.g2o is line i): id stamp, then the VO landmark "
         "id of each of its features (-1: none)\n";
  out.precision(6);
  for (const Impl::Node& node : impl_->nodes) {
    out << node.id << " " << std::fixed << node.stamp;
    out.unsetf(std::ios::floatfield);
    for (int id : node.landmark_ids) out << " " << id;
    out << "\n";
  }
  return out.str();
}

}  // namespace kinect_vo
