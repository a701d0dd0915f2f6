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

std::string csvField(const std::string& text) {
  // Reasons may quote outside text (file names, messages): no control character reaches the file.
  const std::string s = octomap_sink::withoutControlCharacters(text);
  if (s.find_first_of(",\"") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += (c == '"') ? std::string("\"\"") : std::string(1, c == '\n' ? ' ' : c);
  return out + "\"";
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
                 const RunOutcome& run, const MapStage* map_stage) {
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
  std::ofstream(opt.out + "/trajectory.txt") << formatTumTrajectory(comment.str(), run.trajectory);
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
          << "  \"fps\": " << (vo_total_ms > 0 ? processed * 1000.0 / vo_total_ms : 0.0) << ",\n"
          << "  \"fps_with_decoding\": " << (opt.preload ? 0.0 : (run.wall_s > 0 ? processed / run.wall_s : 0.0))
          << ",\n"
          << "  \"wall_s\": " << run.wall_s << ",\n"
          << "  \"vo_ms_median\": " << percentile(vo_ms, 50) << ",\n"
          << "  \"vo_ms_p95\": " << percentile(vo_ms, 95) << ",\n"
          << "  \"vo_cpu_ms_median\": " << percentile(cpu_vo_ms, 50) << ",\n"
          << "  \"vo_cpu_ms_p95\": " << percentile(cpu_vo_ms, 95) << ",\n"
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
