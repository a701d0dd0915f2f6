#include "offline_outputs.h"

#include <sys/resource.h>
#include <sys/stat.h>

#include <cerrno>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

#include <octomap_sink/safe_files.h>

#include "percentile.h"

namespace kinect_vo {
namespace offline {

namespace {

double peakRssMb() {
  struct rusage usage;
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024.0;  // Linux reports kilobytes
}

std::string jsonEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '"' || c == '\\')
      out += '\\', out += c;
    else if (c == '\n')
      out += "\\n";
    else if (static_cast<unsigned char>(c) < 0x20)
      out += ' ';
    else
      out += c;
  }
  return out;
}

double mean(const std::vector<double>& v) {
  double sum = 0.0;
  for (double x : v) sum += x;
  return v.empty() ? 0.0 : sum / v.size();
}

std::string csvField(const std::string& text) {
  // Reasons may quote outside text (file names, messages): no control character reaches the file.
  const std::string s = octomap_sink::withoutControlCharacters(text);
  if (s.find_first_of(",\"") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += (c == '"') ? std::string("\"\"") : std::string(1, c == '\n' ? ' ' : c);
  return out + "\"";
}

// "tx ty tz qx qy qz qw" of a pose.
std::string tumPose(const Eigen::Isometry3d& pose) {
  const Eigen::Quaterniond q = Eigen::Quaterniond(pose.linear()).normalized();
  char text[200];
  std::snprintf(text, sizeof(text), "%.6f %.6f %.6f %.6f %.6f %.6f %.6f", pose.translation().x(),
                pose.translation().y(), pose.translation().z(), q.x(), q.y(), q.z(), q.w());
  return text;
}

const char* outcomeName(LoopRecord::Outcome outcome) {
  switch (outcome) {
    case LoopRecord::kAccepted:
      return "accepted";
    case LoopRecord::kRejectedConsistency:
      return "rejected_consistency";
    case LoopRecord::kRejectedGeometry:
      break;
  }
  return "rejected_geometry";
}

// pose_graph.g2o, pose_graph_landmarks.txt, loops.csv and keyframes.txt.
void writeBackendFiles(const std::string& out, const RunOutcome& run) {
  std::ofstream(out + "/pose_graph.g2o") << run.pose_graph_g2o;
  std::ofstream(out + "/pose_graph_landmarks.txt") << run.landmark_references;
  std::ofstream loops(out + "/loops.csv");
  loops << "query_id,candidate_id,query_stamp,candidate_stamp,by_appearance,by_pose,score,outcome,reason,inliers,"
           "verify_ms\n";
  for (const LoopRecord& r : run.loops) {
    char stamps[100];
    std::snprintf(stamps, sizeof(stamps), "%.6f,%.6f", r.query_stamp, r.candidate_stamp);
    char numbers[60];
    std::snprintf(numbers, sizeof(numbers), "%.4f", r.score);
    char ms[40];
    std::snprintf(ms, sizeof(ms), "%.3f", r.verify_ms);
    loops << r.query_id << "," << r.candidate_id << "," << stamps << "," << (r.by_appearance ? 1 : 0) << ","
          << (r.by_pose ? 1 : 0) << "," << numbers << "," << outcomeName(r.outcome) << "," << csvField(r.reason) << ","
          << r.inliers << "," << ms << "\n";
  }
  std::ofstream keyframes(out + "/keyframes.txt");
  keyframes << "# kinect_vo back-end keyframes: id stamp, raw (VO, fixed frame) tx ty tz qx qy qz qw, corrected (map) "
               "tx ty tz qx qy qz qw\n";
  const BackendSnapshot& s = run.backend_snapshot;
  for (std::size_t k = 0; k < s.ids.size(); ++k) {
    char stamp[40];
    std::snprintf(stamp, sizeof(stamp), "%.6f", s.stamps[k]);
    keyframes << s.ids[k] << " " << stamp << " " << tumPose(s.raw[k]) << " " << tumPose(s.corrected[k]) << "\n";
  }
}

}  // namespace

bool makeDirs(const std::string& path) {
  std::string partial;
  std::stringstream ss(path);
  std::string part;
  if (!path.empty() && path[0] == '/') partial = "/";
  while (std::getline(ss, part, '/')) {
    if (part.empty()) continue;
    partial += part + "/";
    if (::mkdir(partial.c_str(), 0755) != 0 && errno != EEXIST) return false;
  }
  struct stat st;
  return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

int writeOutputs(const Options& opt, const VoConfig& config, const TumDataset& dataset, const FrameNames& names,
                 const RunOutcome& run, MapStage* map_stage) {
  const std::size_t total = run.records.size();
  std::ofstream frames_csv(opt.out + "/frames.csv");
  frames_csv << "index,stamp,state,reason,features,model_size,matches,inliers,iterations,clahe,mask_fraction";
  for (int s = 0; s < kStageCount; ++s) frames_csv << ",ms_" << stageName(s);
  frames_csv << ",ms_vo,ms_load,ms_latency,ms_map,cpu_ms_frontend,cpu_ms_estimator,cpu_ms_map\n";

  std::vector<std::vector<double>> stage_ms(kStageCount);
  std::vector<double> vo_ms, latency_ms, cpu_vo_ms, cpu_map_ms;
  int state_counts[5] = {0, 0, 0, 0, 0};
  int skipped = 0, written = 0, dropped = 0, not_processed = 0;
  double vo_total_ms = 0.0;
  for (std::size_t i = 0; i < total; ++i) {
    const FrameRecord& rec = run.records[i];
    frames_csv << i << "," << std::setprecision(6) << std::fixed << rec.stamp << ",";
    if (rec.kind != FrameRecord::kEstimated) {
      const bool was_skipped = rec.kind == FrameRecord::kSkipped;
      // After a stage failed, frames without a result were never processed, not dropped for being late.
      const bool stopped = !was_skipped && !run.error.empty();
      (was_skipped ? skipped : stopped ? not_processed : dropped) += 1;
      frames_csv << (was_skipped ? "SKIPPED,"
                     : stopped   ? "STOPPED,"
                                 : "DROPPED,")
                 << csvField(was_skipped ? rec.error
                             : stopped   ? run.error
                                         : "a stage was busy")
                 << ",0,0,0,0,0,0,0";
      for (int s = 0; s < kStageCount; ++s) frames_csv << ",0";
      frames_csv << ",0," << std::setprecision(3) << run.load_ms[i] << ",0,0,0,0,0\n";
      continue;
    }
    const FrameResult& r = rec.result;
    double frame_vo_ms = 0.0;
    for (int s = 0; s < kStageCount; ++s) frame_vo_ms += r.stage_ms[s];
    vo_total_ms += frame_vo_ms;
    ++state_counts[static_cast<int>(r.state)];
    vo_ms.push_back(frame_vo_ms);
    latency_ms.push_back(rec.latency_ms);
    for (int s = 0; s < kStageCount; ++s) stage_ms[s].push_back(r.stage_ms[s]);
    if ((r.state == TrackingState::kLost || r.state == TrackingState::kRejected) && !opt.quiet)
      std::cerr << "kinect_vo_offline: frame " << i << " " << toString(r.state) << ": " << r.reason << "\n";

    frames_csv << toString(r.state) << "," << csvField(r.reason) << "," << r.features << "," << r.model_size << ","
               << r.matches << "," << r.inliers << "," << r.iterations << "," << (r.clahe_applied ? 1 : 0) << ","
               << std::setprecision(4) << r.mask_fraction << std::setprecision(3);
    for (int s = 0; s < kStageCount; ++s) frames_csv << "," << r.stage_ms[s];
    frames_csv << "," << frame_vo_ms << "," << run.load_ms[i] << "," << rec.latency_ms << "," << rec.map_ms << ","
               << rec.cpu_frontend_ms << "," << rec.cpu_estimator_ms << "," << rec.cpu_map_ms << "\n";
    cpu_vo_ms.push_back(rec.cpu_frontend_ms + rec.cpu_estimator_ms);
    if (rec.map_ms > 0.0) cpu_map_ms.push_back(rec.cpu_map_ms);
  }
  frames_csv.close();

  // The tracker's record: every frame with a finite pose since its last clean start, in the fixed frame.
  std::ostringstream comment;
  // The dataset's name comes from its dataset.yaml: formatTumTrajectory keeps control characters out.
  comment << "kinect_vo " << config.name << " on " << dataset.info().name
          << ": t tx ty tz qx qy qz qw (camera optical frame " << names.camera_frame << " in the fixed frame "
          << names.fixed_frame << "; " << names.base_frame << " starts at its origin, mount from " << names.mount_source
          << ")";
  if (run.trajectory_dropped > 0) comment << " (the oldest " << run.trajectory_dropped << " poses dropped)";
  // trajectory_vo.txt is always the raw VO; trajectory.txt is the corrected trajectory when the back-end ran.
  std::ofstream(opt.out + "/trajectory_vo.txt") << formatTumTrajectory(comment.str(), run.trajectory);
  if (run.backend) {
    std::ostringstream corrected;
    corrected << "kinect_vo " << config.name << " on " << dataset.info().name
              << ", corrected by the back-end: t tx ty tz qx qy qz qw (camera optical frame " << names.camera_frame
              << " in map; each frame at its keyframe's corrected pose; map = " << names.fixed_frame
              << " until the first correction)";
    std::ofstream(opt.out + "/trajectory.txt") << formatTumTrajectory(corrected.str(), run.corrected_trajectory);
    writeBackendFiles(opt.out, run);
  } else {
    std::ofstream(opt.out + "/trajectory.txt") << formatTumTrajectory(comment.str(), run.trajectory);
  }
  written = static_cast<int>(run.trajectory.size());

  const int processed = static_cast<int>(vo_ms.size());

  std::ofstream rss_csv(opt.out + "/rss.csv");
  rss_csv << "frame,wall_s,rss_mb,landmarks,map_poses,finished\n" << std::fixed;
  for (const RssSample& r : run.rss)
    rss_csv << r.frame << "," << std::setprecision(3) << r.wall_s << "," << r.rss_mb << "," << r.landmarks << ","
            << r.map_poses << "," << (r.finished ? 1 : 0) << "\n";
  rss_csv.close();

  std::string map_error;
  octomap_sink::LeafCounts map_leaves;
  bool map_rebuilt = false;
  // With the back-end the map follows the corrections: rebuilt from the keyframes' clouds at their corrected
  // poses (the per-frame map stays the VO's when no keyframe cloud was kept).
  if (map_stage && run.backend) map_rebuilt = map_stage->rebuildAtKeyframes(run.backend_snapshot);
  if (map_stage) {
    map_error = map_stage->map().saveBt(opt.out + "/map.bt");
    if (!map_error.empty()) std::cerr << "kinect_vo_offline: cannot write map.bt: " << map_error << "\n";
    map_leaves = map_stage->map().leafCounts();
  }
  const std::vector<double> no_inserts;
  const std::vector<double>& insert_ms = map_stage ? map_stage->insertMs() : no_inserts;
  std::ofstream summary(opt.out + "/summary.json");
  summary << std::fixed << std::setprecision(3);
  summary << "{\n  \"dataset\": \"" << jsonEscape(octomap_sink::withoutControlCharacters(dataset.info().name))
          << "\",\n"
          << "  \"error\": \"" << jsonEscape(run.error) << "\",\n"
          << "  \"config\": \"" << jsonEscape(config.name) << "\",\n"
          << "  \"ransac_seed\": " << config.ransac.seed << ",\n"
          << "  \"depth_registration\": \"" << jsonEscape(dataset.registrationNote()) << "\",\n"
          << "  \"depth_to_rgb\": {\"applied\": " << (dataset.registersDepth() ? "true" : "false")
          << ", \"scale\": " << std::setprecision(4) << dataset.registration().scale
          << ", \"shift_u\": " << dataset.registration().shift_u << ", \"shift_v\": " << dataset.registration().shift_v
          << "},\n"
          << std::setprecision(3) << "  \"preload\": " << (opt.preload ? "true" : "false") << ",\n"
          << "  \"mode\": \"" << (opt.sequential ? "sequential" : "staged") << "\",\n"
          << "  \"frames_in\": " << total << ",\n"
          << "  \"frames_processed\": " << processed << ",\n"
          << "  \"frames_skipped\": " << skipped << ",\n"
          << "  \"frames_dropped\": " << dropped << ",\n"
          << "  \"frames_not_processed\": " << not_processed << ",\n"
          << "  \"frames_map_dropped\": " << run.counts.dropped_before_map << ",\n"
          << "  \"realtime_hz\": " << opt.realtime_hz << ",\n"
          << "  \"poses_written\": " << written << ",\n"
          << "  \"frames_tracking\": " << state_counts[0] << ",\n"
          << "  \"frames_static\": " << state_counts[1] << ",\n"
          << "  \"frames_lost\": " << state_counts[2] << ",\n"
          << "  \"frames_recovered\": " << state_counts[3] << ",\n"
          << "  \"frames_rejected\": " << state_counts[4] << ",\n"
          << "  \"landmarks\": " << run.landmarks << ",\n"
          << "  \"map_poses\": " << run.map_poses << ",\n"
          << "  \"map\": " << (map_stage ? "true" : "false") << ",\n"
          << "  \"map_resolution_m\": " << (map_stage ? opt.map_resolution : 0.0) << ",\n"
          << "  \"map_frames_inserted\": " << insert_ms.size() << ",\n"
          << "  \"map_frames_not_tracked\": " << (map_stage ? map_stage->skippedUntracked() : 0) << ",\n"
          << "  \"map_insert_ms_median\": " << percentile(insert_ms, 50) << ",\n"
          << "  \"map_insert_ms_p95\": " << percentile(insert_ms, 95) << ",\n"
          << "  \"map_insert_cpu_ms_median\": " << percentile(cpu_map_ms, 50) << ",\n"
          << "  \"map_insert_cpu_ms_p95\": " << percentile(cpu_map_ms, 95) << ",\n"
          << "  \"map_occupied_leaves\": " << map_leaves.occupied << ",\n"
          << "  \"map_free_leaves\": " << map_leaves.free << ",\n"
          << "  \"map_memory_mb\": " << (map_stage ? map_stage->map().memoryUsage() / (1024.0 * 1024.0) : 0.0) << ",\n"
          << "  \"map_file\": \"" << (map_stage && map_error.empty() ? "map.bt" : "") << "\",\n"
          << "  \"map_rebuilt_from_keyframes\": " << (map_rebuilt ? "true" : "false") << ",\n"
          << "  \"map_rebuild_ms\": " << (map_stage ? map_stage->rebuildMs() : 0.0) << ",\n"
          << "  \"map_keyframe_clouds_mb\": "
          << (map_stage ? map_stage->keyframeClouds().bytes() / (1024.0 * 1024.0) : 0.0) << ",\n"
          << "  \"backend\": " << (run.backend ? "true" : "false") << ",\n"
          << "  \"backend_keyframes\": " << run.backend_status.keyframes << ",\n"
          << "  \"backend_loops_found\": " << run.backend_status.loops_found << ",\n"
          << "  \"backend_loops_accepted\": " << run.backend_status.loops_accepted << ",\n"
          << "  \"backend_loops_rejected\": " << run.backend_status.loops_rejected << ",\n"
          << "  \"backend_optimisations\": " << run.backend_status.optimisations << ",\n"
          << "  \"backend_cpu_ms_total\": " << run.backend_status.cpu_ms << ",\n"
          << "  \"backend_cpu_ms_per_keyframe\": "
          << (run.backend_status.keyframes ? run.backend_status.cpu_ms / run.backend_status.keyframes : 0.0) << ",\n"
          << "  \"backend_query_ms_per_keyframe\": "
          << (run.backend_status.keyframes ? run.backend_status.query_ms_total / run.backend_status.keyframes : 0.0)
          << ",\n"
          << "  \"backend_optimise_ms_mean\": "
          << (run.backend_status.optimisations ? run.backend_status.optimise_ms_total / run.backend_status.optimisations
                                               : 0.0)
          << ",\n"
          << "  \"backend_finish_s\": " << run.backend_finish_s << ",\n"
          << "  \"fps\": " << (vo_total_ms > 0 ? processed * 1000.0 / vo_total_ms : 0.0) << ",\n"
          << "  \"fps_with_decoding\": " << (opt.preload ? 0.0 : (run.wall_s > 0 ? processed / run.wall_s : 0.0))
          << ",\n"
          << "  \"wall_s\": " << run.wall_s << ",\n"
          << "  \"vo_ms_median\": " << percentile(vo_ms, 50) << ",\n"
          << "  \"vo_ms_p95\": " << percentile(vo_ms, 95) << ",\n"
          << "  \"vo_cpu_ms_median\": " << percentile(cpu_vo_ms, 50) << ",\n"
          << "  \"vo_cpu_ms_p95\": " << percentile(cpu_vo_ms, 95) << ",\n"
          << "  \"vo_cpu_ms_mean\": " << mean(cpu_vo_ms)
          << ",\n"
          // --sequential runs the back-end inside the tracker's thread: its CPU is in cpu_vo_ms, taken out here.
          << "  \"vo_cpu_ms_mean_without_backend\": "
          << (cpu_vo_ms.empty()
                  ? 0.0
                  : mean(cpu_vo_ms) - (opt.sequential ? run.backend_status.cpu_ms / cpu_vo_ms.size() : 0.0))
          << ",\n"
          << "  \"load_ms_median\": " << percentile(run.load_ms, 50) << ",\n"
          << "  \"output_hz\": " << (run.wall_s > 0 ? processed / run.wall_s : 0.0) << ",\n"
          << "  \"latency_ms_median\": " << percentile(latency_ms, 50) << ",\n"
          << "  \"latency_ms_p99\": " << percentile(latency_ms, 99) << ",\n"
          << "  \"stage_ms_median\": {";
  for (int s = 0; s < kStageCount; ++s)
    summary << (s ? ", " : "") << "\"" << stageName(s) << "\": " << percentile(stage_ms[s], 50);
  summary << "},\n  \"stage_ms_p95\": {";
  for (int s = 0; s < kStageCount; ++s)
    summary << (s ? ", " : "") << "\"" << stageName(s) << "\": " << percentile(stage_ms[s], 95);
  summary << "},\n  \"rss_mb_end\": " << run.rss.back().rss_mb << ",\n  \"peak_rss_mb\": " << peakRssMb() << "\n}\n";
  summary.close();
  std::ofstream(opt.out + "/config_effective.yaml") << toYaml(config);

  std::cout << "kinect_vo_offline: " << processed << "/" << total << " frames (" << state_counts[0] << " tracking, "
            << state_counts[1] << " static, " << state_counts[2] << " lost, " << state_counts[3] << " recovered, "
            << state_counts[4] << " rejected, " << skipped << " unreadable), VO " << std::fixed << std::setprecision(1)
            << (vo_total_ms > 0 ? processed * 1000.0 / vo_total_ms : 0.0) << " fps; wrote " << opt.out << "\n";
  if (!run.error.empty()) {
    std::cerr << "kinect_vo_offline: " << run.error << " (outputs hold the frames before it)\n";
    return 3;
  }
  return map_error.empty() ? 0 : 1;
}

}  // namespace offline
}  // namespace kinect_vo
