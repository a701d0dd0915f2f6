// kinect_vo_offline: runs the visual odometry over a TUM-format RGB-D directory without ROS and writes
// trajectory.txt (TUM format), frames.csv (one row per frame), rss.csv (memory over time), summary.json and the
// occupancy map map.bt (octomap_sink's core, no ROS) into the output directory.

#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>

#include "kinect_vo/staged_pipeline.h"
#include "kinect_vo/tum_dataset.h"
#include "percentile.h"
#include "kinect_vo/visual_odometry.h"
#include "map_stage.h"
#include <octomap_sink/SafeFiles.h>

namespace {

using kinect_vo::percentile;

using Clock = std::chrono::steady_clock;
using kinect_vo::FrameResult;

const char* const kUsage =
    "usage: kinect_vo_offline --dataset DIR --out DIR [options]\n"
    "  --dataset DIR     TUM-format directory: associations.txt, rgb/, depth/, dataset.yaml\n"
    "  --out DIR         output directory (created): trajectory.txt, frames.csv, rss.csv, summary.json,\n"
    "                    map.bt (OctoMap of the tracked frames; z up, x along the first camera's view)\n"
    "  --config YAML     configuration file (see config/*.yaml); default: the 'default' configuration\n"
    "  --preset NAME     named configuration instead of a file: default | thesis\n"
    "  --seed N          RANSAC random seed (overrides the configuration)\n"
    "  --frames N        process at most N frames\n"
    "  --preload         decode every frame before timing starts (measures the VO alone)\n"
    "  --loops N         play the sequence N times with time running forward (a revisit, not a reset)\n"
    "  --realtime HZ     pace input like a sensor at HZ; a busy stage drops frames (default: unpaced, every\n"
    "                    frame waits for the stages, which measures throughput)\n"
    "  --threads N       OpenCV worker threads (default: all cores)\n"
    "  --map-resolution M  voxel edge of the occupancy map [m] (default 0.10)\n"
    "  --no-map          no map stage (no map.bt)\n"
    "  --sequential      one thread: each frame goes through the front-end, the estimator and the map before\n"
    "                    the next one is read (the reference the staged path must equal when nothing drops)\n"
    "  --rss-every N     record the resident memory every N estimated frames in rss.csv (default 100)\n"
    "  --registration M  auto (default): depth not registered to colour is registered with dataset.yaml's\n"
    "                    depth_to_rgb or a mapping estimated from the frames; off: treat it as registered\n"
    "  --quiet           no progress bar\n"
    "  --inject-failure STAGE:N  for tests of the failure path: the motion or map stage throws at frame N\n"
    "                    (the run then stops, writes what it has and exits 3 with the reason)\n"
    "exit status: 0 done, 1 map.bt not written, 2 unusable arguments or dataset, 3 a stage failed (outputs\n"
    "hold the frames before the failure; summary.json's \"error\" says why)\n";

struct Options {
  std::string dataset, out, config, preset;
  long seed = -1;
  long max_frames = -1;
  int threads = -1;
  double realtime_hz = 0.0;
  int loops = 1;
  std::string registration = "auto";
  double map_resolution = 0.10;  // [m]
  bool map = true;
  bool sequential = false;
  long rss_every = 100;
  bool preload = false;
  bool quiet = false;
  std::string inject_stage;  // "motion" or "map": that stage throws at frame inject_frame (tests only)
  long inject_frame = -1;
};

bool parseArgs(int argc, char** argv, Options& o, std::string& error) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](std::string& into) {
      if (i + 1 >= argc) {
        error = a + " needs a value";
        return false;
      }
      into = argv[++i];
      return true;
    };
    std::string v;
    try {
      if (a == "--dataset") { if (!value(o.dataset)) return false; }
      else if (a == "--out") { if (!value(o.out)) return false; }
      else if (a == "--config") { if (!value(o.config)) return false; }
      else if (a == "--preset") { if (!value(o.preset)) return false; }
      else if (a == "--seed") { if (!value(v)) return false; o.seed = std::stol(v); }
      else if (a == "--frames") {
        if (!value(v)) return false;
        o.max_frames = std::stol(v);
        if (o.max_frames < 1) {
          error = "--frames takes a count >= 1";
          return false;
        }
      }
      else if (a == "--inject-failure") {
        if (!value(v)) return false;
        const std::size_t colon = v.find(':');
        o.inject_stage = v.substr(0, colon);
        if (colon == std::string::npos || (o.inject_stage != "motion" && o.inject_stage != "map")) {
          error = "--inject-failure takes motion:N or map:N";
          return false;
        }
        o.inject_frame = std::stol(v.substr(colon + 1));
      }
      else if (a == "--threads") { if (!value(v)) return false; o.threads = std::stoi(v); }
      else if (a == "--loops") {
        if (!value(v)) return false;
        o.loops = std::stoi(v);
        if (o.loops < 1 || o.loops > 100000) {
          error = "--loops takes a count 1 .. 100000";
          return false;
        }
      }
      else if (a == "--realtime") {
        if (!value(v)) return false;
        o.realtime_hz = std::stod(v);
        if (!(o.realtime_hz > 0.0 && o.realtime_hz <= 1000.0)) {
          error = "--realtime takes a rate in Hz (0 < rate <= 1000)";
          return false;
        }
      }
      else if (a == "--registration") {
        if (!value(o.registration)) return false;
        if (o.registration != "auto" && o.registration != "off") {
          error = "--registration takes auto or off";
          return false;
        }
      }
      else if (a == "--map-resolution") {
        if (!value(v)) return false;
        o.map_resolution = std::stod(v);
        if (!(o.map_resolution >= 0.01 && o.map_resolution <= 10.0)) {
          error = "--map-resolution takes a voxel edge in metres (0.01 .. 10)";
          return false;
        }
      }
      else if (a == "--rss-every") {
        if (!value(v)) return false;
        o.rss_every = std::stol(v);
        if (o.rss_every < 1) {
          error = "--rss-every takes a count >= 1";
          return false;
        }
      }
      else if (a == "--no-map") o.map = false;
      else if (a == "--sequential") o.sequential = true;
      else if (a == "--preload") o.preload = true;
      else if (a == "--quiet") o.quiet = true;
      else if (a == "-h" || a == "--help") { error = "help"; return false; }
      else { error = "unknown option " + a; return false; }
    } catch (const std::exception&) {
      error = a + " needs a number, got '" + v + "'";
      return false;
    }
  }
  if (o.dataset.empty() || o.out.empty()) {
    error = "--dataset and --out are required";
    return false;
  }
  if (!o.config.empty() && !o.preset.empty()) {
    error = "--config and --preset exclude each other (a config file can say base: NAME)";
    return false;
  }
  if (o.sequential && o.realtime_hz > 0.0) {
    error = "--sequential and --realtime exclude each other (one thread cannot drop frames)";
    return false;
  }
  return true;
}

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

// Resident memory now [MB] (/proc/self/statm's second field is in pages).
double currentRssMb() {
  std::ifstream statm("/proc/self/statm");
  long size_pages = 0, resident_pages = 0;
  if (!(statm >> size_pages >> resident_pages)) return 0.0;
  return resident_pages * static_cast<double>(::sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

double peakRssMb() {
  struct rusage usage;
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024.0;  // Linux reports kilobytes
}

std::string jsonEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\', out += c;
    else if (c == '\n') out += "\\n";
    else if (static_cast<unsigned char>(c) < 0x20) out += ' ';
    else out += c;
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

void progressBar(std::size_t done, std::size_t total, double fps, int lost) {
  const int width = 30;
  const int filled = total ? static_cast<int>(width * done / total) : width;
  std::fprintf(stderr, "\r[%s%s] %zu/%zu  %.1f fps  lost %d ", std::string(filled, '#').c_str(),
               std::string(width - filled, ' ').c_str(), done, total, fps, lost);
  std::fflush(stderr);
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  std::string error;
  if (!parseArgs(argc, argv, opt, error)) {
    if (error == "help") {
      std::cout << kUsage;
      return 0;
    }
    std::cerr << "kinect_vo_offline: " << error << "\n" << kUsage;
    return 2;
  }
  if (opt.threads > 0) cv::setNumThreads(opt.threads);

  kinect_vo::VoConfig config = kinect_vo::VoConfig::defaults();
  if (!opt.preset.empty() && !kinect_vo::VoConfig::byName(opt.preset, config)) {
    std::cerr << "kinect_vo_offline: unknown preset '" << opt.preset << "' (default, thesis)\n";
    return 2;
  }
  if (!opt.config.empty()) {
    error = kinect_vo::loadVoConfig(opt.config, config);
    if (!error.empty()) {
      std::cerr << "kinect_vo_offline: " << error << "\n";
      return 2;
    }
  }
  if (opt.seed >= 0) config.ransac.seed = static_cast<std::uint32_t>(opt.seed);

  kinect_vo::TumDataset dataset;
  error = dataset.open(opt.dataset, opt.registration == "off" ? kinect_vo::RegistrationMode::kOff
                                                               : kinect_vo::RegistrationMode::kAuto);
  if (!error.empty()) {
    std::cerr << "kinect_vo_offline: " << error << "\n";
    return 2;
  }
  if (!dataset.registrationNote().empty() && !opt.quiet) std::cerr << "kinect_vo_offline: " << dataset.registrationNote() << "\n";
  if (dataset.skippedLines() > 0)
    std::cerr << "kinect_vo_offline: skipped " << dataset.skippedLines() << " malformed lines in associations.txt (first: "
              << dataset.firstSkipReason() << ")\n";
  if (!makeDirs(opt.out)) {
    std::cerr << "kinect_vo_offline: cannot create output directory '" << opt.out << "': " << std::strerror(errno) << "\n";
    return 2;
  }
  std::ofstream trajectory(opt.out + "/trajectory.txt"), frames_csv(opt.out + "/frames.csv");
  if (!trajectory || !frames_csv) {
    std::cerr << "kinect_vo_offline: cannot write into '" << opt.out << "'\n";
    return 2;
  }

  const std::size_t per_loop =
      opt.max_frames >= 0 ? std::min<std::size_t>(opt.max_frames, dataset.size()) : dataset.size();
  const std::size_t total = per_loop * static_cast<std::size_t>(opt.loops);
  // Each loop continues the clock: stamps shift by the sequence's span plus one frame period, so the
  // estimator sees the camera come back to where it started, not a time jump.
  const double first_stamp = dataset.entries()[0].rgb_stamp, last_stamp = dataset.entries()[per_loop - 1].rgb_stamp;
  const double loop_span =
      per_loop > 1 ? (last_stamp - first_stamp) * static_cast<double>(per_loop) / (per_loop - 1) : 1.0 / 30.0;
  const bool show_progress = !opt.quiet && ::isatty(STDERR_FILENO);

  // Preloading separates decoding from the VO's own cost.
  std::vector<kinect_vo::RgbdFrame> preloaded;
  std::vector<std::string> preload_errors;
  std::vector<double> load_ms(total, 0.0);
  if (opt.preload) {
    preloaded.resize(per_loop);
    preload_errors.resize(per_loop);
    for (std::size_t i = 0; i < per_loop; ++i) {
      const Clock::time_point t = Clock::now();
      preload_errors[i] = dataset.load(i, preloaded[i]);
      load_ms[i] = std::chrono::duration<double, std::milli>(Clock::now() - t).count();
    }
  }

  // The dataset's name comes from its dataset.yaml: no control character may start a line of its own.
  trajectory << "# kinect_vo " << octomap_sink::withoutControlCharacters(config.name) << " on "
             << octomap_sink::withoutControlCharacters(dataset.info().name)
             << ": t tx ty tz qx qy qz qw (camera optical frame in the first camera's frame)\n";
  trajectory << std::fixed;
  frames_csv << "index,stamp,state,reason,features,model_size,matches,inliers,iterations,clahe,mask_fraction";
  for (int s = 0; s < kinect_vo::kStageCount; ++s) frames_csv << ",ms_" << kinect_vo::stageName(s);
  frames_csv << ",ms_vo,ms_load,ms_latency,ms_map,cpu_ms_frontend,cpu_ms_estimator,cpu_ms_map\n";

  // What happened to each input frame; filled by the grab loop and the motion stage's callback.
  struct Record {
    enum Kind { kPending, kSkipped, kEstimated } kind = kPending;
    double stamp = 0.0;
    std::string error;
    FrameResult result;
    double latency_ms = 0.0;
    double map_ms = 0.0;  // the map stage's insertion [ms]; 0 when the frame did not enter the map
    double cpu_frontend_ms = 0.0, cpu_estimator_ms = 0.0, cpu_map_ms = 0.0;  // thread CPU time [ms]
  };
  std::vector<Record> records(total);
  std::mutex records_mutex;
  std::atomic<int> estimated_count{0}, lost_count{0};

  std::unique_ptr<kinect_vo::MapStage> map_stage;
  if (opt.map) {
    octomap_sink::MapParams map_params;
    map_params.resolution = opt.map_resolution;
    map_stage = std::make_unique<kinect_vo::MapStage>(map_params);
  }

  // Resident memory over time, sampled by the motion stage (which alone may read the landmark map).
  struct RssSample {
    std::int64_t frame;
    double wall_s, rss_mb;
    std::size_t landmarks, map_poses;
    bool finished;  // taken after the stages stopped (their buffers and the preloaded frames may be gone)
  };
  std::vector<RssSample> rss_samples;
  Clock::time_point run_start = Clock::now();

  // The motion stage's result for frame `index` (motion thread, or the caller's with --sequential).
  auto on_pose = [&](std::int64_t index, const FrameResult& result, double latency_ms, double cpu_frontend_ms,
                     double cpu_estimator_ms, const kinect_vo::LandmarkMap& landmarks) {
    if (opt.inject_stage == "motion" && index == opt.inject_frame)
      throw std::runtime_error("injected failure at frame " + std::to_string(index));
    std::lock_guard<std::mutex> lock(records_mutex);
    Record& rec = records[index];
    rec.kind = Record::kEstimated;
    rec.result = result;
    rec.latency_ms = latency_ms;
    rec.cpu_frontend_ms = cpu_frontend_ms;
    rec.cpu_estimator_ms = cpu_estimator_ms;
    const int estimated = ++estimated_count;
    if (result.state == kinect_vo::TrackingState::kLost) ++lost_count;
    if ((estimated - 1) % opt.rss_every == 0)
      rss_samples.push_back({index, std::chrono::duration<double>(Clock::now() - run_start).count(), currentRssMb(),
                             landmarks.landmarkCount(), landmarks.poseCount(), false});
  };
  // The map stage (map thread, or the caller's with --sequential): only it touches map_stage until finish().
  auto on_map = [&](std::int64_t index, const FrameResult& result, const cv::Mat& cloud) {
    if (opt.inject_stage == "map" && index == opt.inject_frame)
      throw std::runtime_error("injected failure at frame " + std::to_string(index));
    if (!map_stage || !map_stage->add(result, cloud)) return;
    std::lock_guard<std::mutex> lock(records_mutex);
    records[index].map_ms = map_stage->lastInsertMs();
    records[index].cpu_map_ms = map_stage->lastInsertCpuMs();
  };

  const bool paced = opt.realtime_hz > 0.0;
  std::unique_ptr<kinect_vo::VisualOdometry> sequential_vo;
  std::unique_ptr<kinect_vo::StagedPipeline> pipeline;
  if (opt.sequential) {
    sequential_vo = std::make_unique<kinect_vo::VisualOdometry>(config);
  } else {
    // The callbacks run only after a submit(), i.e. once `pipeline` is set.
    pipeline = std::make_unique<kinect_vo::StagedPipeline>(
        config, /*drop_when_busy=*/paced,
        [&](const kinect_vo::PipelineItem& item) {
          on_pose(item.index, item.result, (item.pose_done - item.arrival) * 1000.0, item.frontend_cpu_ms,
                  item.estimator_cpu_ms, pipeline->estimator().map());
        },
        [&](const kinect_vo::PipelineItem& item) { on_map(item.index, item.result, item.features.cloud); });
  }

  kinect_vo::RgbdFrame frame;
  run_start = Clock::now();
  // Whatever a stage throws stops the run but not the outputs: the frames before it are written below.
  std::string run_error;
  try {
  for (std::size_t i = 0; i < total; ++i) {
    if (paced) {
      // The sensor's clock: frame i is due at i / rate after the start, whatever the stages are doing.
      std::this_thread::sleep_until(run_start + std::chrono::duration_cast<Clock::duration>(
                                                    std::chrono::duration<double>(i / opt.realtime_hz)));
    }
    const Clock::time_point load_start = Clock::now();
    const std::size_t source = i % per_loop;
    if (opt.preload) {
      error = preload_errors[source];
      if (opt.loops > 1) frame = preloaded[source];  // shares the pixels; nothing downstream writes them
      else frame = std::move(preloaded[source]);     // free the preloaded copy as we go
    } else {
      error = dataset.load(source, frame);
      load_ms[i] = std::chrono::duration<double, std::milli>(Clock::now() - load_start).count();
    }
    const double stamp = dataset.entries()[source].rgb_stamp + static_cast<double>(i / per_loop) * loop_span;
    frame.stamp = stamp;
    {
      std::lock_guard<std::mutex> lock(records_mutex);
      records[i].stamp = stamp;
      if (!error.empty()) {
        records[i].kind = Record::kSkipped;
        records[i].error = error;
      }
    }
    if (!error.empty()) {
      // An unreadable frame has no pose of its own; it is recorded and skipped.
      if (!opt.quiet) std::cerr << (show_progress ? "\n" : "") << "kinect_vo_offline: frame " << i << ": " << error << "\n";
      continue;
    }
    if (sequential_vo) {
      // One thread does both halves: its CPU time is the front-end's and the estimator's together.
      const double arrival = kinect_vo::StagedPipeline::now();
      const double cpu_start = kinect_vo::StagedPipeline::threadCpuMs();
      const FrameResult result = sequential_vo->process(frame);
      on_pose(static_cast<std::int64_t>(i), result, (kinect_vo::StagedPipeline::now() - arrival) * 1000.0,
              kinect_vo::StagedPipeline::threadCpuMs() - cpu_start, 0.0, sequential_vo->map());
      on_map(static_cast<std::int64_t>(i), result, sequential_vo->lastFrame().cloud);
    } else if (!pipeline->submit(static_cast<std::int64_t>(i), std::move(frame))) {
      break;  // a stage failed: its reason is in pipeline->error()
    }
    frame = kinect_vo::RgbdFrame();
    if (show_progress && (i % 5 == 0 || i + 1 == total)) {
      const double elapsed = std::chrono::duration<double>(Clock::now() - run_start).count();
      progressBar(i + 1, total, elapsed > 0 ? estimated_count / elapsed : 0.0, lost_count);
    }
  }
  } catch (...) {
    run_error = "stopped: " + kinect_vo::describeCurrentException();
  }
  if (pipeline) {
    pipeline->finish();
    if (run_error.empty() && !pipeline->error().empty()) run_error = "stopped: " + pipeline->error();
  }
  if (!run_error.empty()) {
    if (show_progress) std::fprintf(stderr, "\n");
    std::cerr << "kinect_vo_offline: " << run_error << "\n";
  }
  const double wall_s = std::chrono::duration<double>(Clock::now() - run_start).count();
  const kinect_vo::PipelineCounts counts = pipeline ? pipeline->counts() : kinect_vo::PipelineCounts();
  const kinect_vo::LandmarkMap& landmarks = pipeline ? pipeline->estimator().map() : sequential_vo->map();
  rss_samples.push_back({static_cast<std::int64_t>(total) - 1, wall_s, currentRssMb(), landmarks.landmarkCount(),
                         landmarks.poseCount(), true});

  std::vector<std::vector<double>> stage_ms(kinect_vo::kStageCount);
  std::vector<double> vo_ms, latency_ms, cpu_vo_ms, cpu_map_ms;
  int state_counts[5] = {0, 0, 0, 0, 0};
  int skipped = 0, written = 0, dropped = 0, not_processed = 0;
  double vo_total_ms = 0.0;
  for (std::size_t i = 0; i < total; ++i) {
    const Record& rec = records[i];
    frames_csv << i << "," << std::setprecision(6) << std::fixed << rec.stamp << ",";
    if (rec.kind != Record::kEstimated) {
      const bool was_skipped = rec.kind == Record::kSkipped;
      // After a stage failed, frames without a result were never processed, not dropped for being late.
      const bool stopped = !was_skipped && !run_error.empty();
      (was_skipped ? skipped : stopped ? not_processed : dropped) += 1;
      frames_csv << (was_skipped ? "SKIPPED," : stopped ? "STOPPED," : "DROPPED,")
                 << csvField(was_skipped ? rec.error : stopped ? run_error : "a stage was busy") << ",0,0,0,0,0,0,0";
      for (int s = 0; s < kinect_vo::kStageCount; ++s) frames_csv << ",0";
      frames_csv << ",0," << std::setprecision(3) << load_ms[i] << ",0,0,0,0,0\n";
      continue;
    }
    const FrameResult& r = rec.result;
    double frame_vo_ms = 0.0;
    for (int s = 0; s < kinect_vo::kStageCount; ++s) frame_vo_ms += r.stage_ms[s];
    vo_total_ms += frame_vo_ms;
    ++state_counts[static_cast<int>(r.state)];
    vo_ms.push_back(frame_vo_ms);
    latency_ms.push_back(rec.latency_ms);
    for (int s = 0; s < kinect_vo::kStageCount; ++s) stage_ms[s].push_back(r.stage_ms[s]);
    if ((r.state == kinect_vo::TrackingState::kLost || r.state == kinect_vo::TrackingState::kRejected) && !opt.quiet)
      std::cerr << "kinect_vo_offline: frame " << i << " " << kinect_vo::toString(r.state) << ": " << r.reason << "\n";

    const Eigen::Quaterniond q(r.world_T_camera.linear());
    const Eigen::Vector3d p = r.world_T_camera.translation();
    trajectory << std::setprecision(6) << rec.stamp << std::setprecision(7) << " " << p.x() << " " << p.y() << " "
               << p.z() << " " << q.x() << " " << q.y() << " " << q.z() << " " << q.w() << "\n";
    ++written;
    frames_csv << kinect_vo::toString(r.state) << "," << csvField(r.reason) << "," << r.features << ","
               << r.model_size << "," << r.matches << "," << r.inliers << "," << r.iterations << ","
               << (r.clahe_applied ? 1 : 0) << "," << std::setprecision(4) << r.mask_fraction << std::setprecision(3);
    for (int s = 0; s < kinect_vo::kStageCount; ++s) frames_csv << "," << r.stage_ms[s];
    frames_csv << "," << frame_vo_ms << "," << load_ms[i] << "," << rec.latency_ms << "," << rec.map_ms << ","
               << rec.cpu_frontend_ms << "," << rec.cpu_estimator_ms << "," << rec.cpu_map_ms << "\n";
    cpu_vo_ms.push_back(rec.cpu_frontend_ms + rec.cpu_estimator_ms);
    if (rec.map_ms > 0.0) cpu_map_ms.push_back(rec.cpu_map_ms);
  }
  if (show_progress) std::fprintf(stderr, "\n");
  trajectory.close();
  frames_csv.close();

  const int processed = static_cast<int>(vo_ms.size());

  std::ofstream rss_csv(opt.out + "/rss.csv");
  rss_csv << "frame,wall_s,rss_mb,landmarks,map_poses,finished\n" << std::fixed;
  for (const RssSample& r : rss_samples)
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
  summary << "{\n  \"dataset\": \"" << jsonEscape(octomap_sink::withoutControlCharacters(dataset.info().name)) << "\",\n"
          << "  \"error\": \"" << jsonEscape(run_error) << "\",\n"
          << "  \"config\": \"" << jsonEscape(config.name) << "\",\n"
          << "  \"ransac_seed\": " << config.ransac.seed << ",\n"
          << "  \"depth_registration\": \"" << jsonEscape(dataset.registrationNote()) << "\",\n"
          << "  \"depth_to_rgb\": {\"applied\": " << (dataset.registersDepth() ? "true" : "false")
          << ", \"scale\": " << std::setprecision(4) << dataset.registration().scale
          << ", \"shift_u\": " << dataset.registration().shift_u << ", \"shift_v\": " << dataset.registration().shift_v
          << "},\n" << std::setprecision(3)
          << "  \"preload\": " << (opt.preload ? "true" : "false") << ",\n"
          << "  \"mode\": \"" << (opt.sequential ? "sequential" : "staged") << "\",\n"
          << "  \"frames_in\": " << total << ",\n"
          << "  \"frames_processed\": " << processed << ",\n"
          << "  \"frames_skipped\": " << skipped << ",\n"
          << "  \"frames_dropped\": " << dropped << ",\n"
          << "  \"frames_not_processed\": " << not_processed << ",\n"
          << "  \"frames_map_dropped\": " << counts.dropped_before_map << ",\n"
          << "  \"realtime_hz\": " << opt.realtime_hz << ",\n"
          << "  \"poses_written\": " << written << ",\n"
          << "  \"frames_tracking\": " << state_counts[0] << ",\n"
          << "  \"frames_static\": " << state_counts[1] << ",\n"
          << "  \"frames_lost\": " << state_counts[2] << ",\n"
          << "  \"frames_recovered\": " << state_counts[3] << ",\n"
          << "  \"frames_rejected\": " << state_counts[4] << ",\n"
          << "  \"landmarks\": " << landmarks.landmarkCount() << ",\n"
          << "  \"map_poses\": " << landmarks.poseCount() << ",\n"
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
          << "  \"fps_with_decoding\": "
          << (opt.preload ? 0.0 : (wall_s > 0 ? processed / wall_s : 0.0)) << ",\n"
          << "  \"wall_s\": " << wall_s << ",\n"
          << "  \"vo_ms_median\": " << percentile(vo_ms, 50) << ",\n"
          << "  \"vo_ms_p95\": " << percentile(vo_ms, 95) << ",\n"
          << "  \"vo_cpu_ms_median\": " << percentile(cpu_vo_ms, 50) << ",\n"
          << "  \"vo_cpu_ms_p95\": " << percentile(cpu_vo_ms, 95) << ",\n"
          << "  \"load_ms_median\": " << percentile(load_ms, 50) << ",\n"
          << "  \"output_hz\": " << (wall_s > 0 ? processed / wall_s : 0.0) << ",\n"
          << "  \"latency_ms_median\": " << percentile(latency_ms, 50) << ",\n"
          << "  \"latency_ms_p99\": " << percentile(latency_ms, 99) << ",\n"
          << "  \"stage_ms_median\": {";
  for (int s = 0; s < kinect_vo::kStageCount; ++s)
    summary << (s ? ", " : "") << "\"" << kinect_vo::stageName(s) << "\": " << percentile(stage_ms[s], 50);
  summary << "},\n  \"stage_ms_p95\": {";
  for (int s = 0; s < kinect_vo::kStageCount; ++s)
    summary << (s ? ", " : "") << "\"" << kinect_vo::stageName(s) << "\": " << percentile(stage_ms[s], 95);
  summary << "},\n  \"rss_mb_end\": " << rss_samples.back().rss_mb << ",\n  \"peak_rss_mb\": " << peakRssMb()
          << "\n}\n";
  summary.close();
  std::ofstream(opt.out + "/config_effective.yaml") << kinect_vo::toYaml(config);

  std::cout << "kinect_vo_offline: " << processed << "/" << total << " frames (" << state_counts[0] << " tracking, "
            << state_counts[1] << " static, " << state_counts[2] << " lost, " << state_counts[3] << " recovered, "
            << state_counts[4] << " rejected, " << skipped << " unreadable), VO " << std::fixed << std::setprecision(1)
            << (vo_total_ms > 0 ? processed * 1000.0 / vo_total_ms : 0.0) << " fps; wrote " << opt.out << "\n";
  if (!run_error.empty()) {
    std::cerr << "kinect_vo_offline: " << run_error << " (outputs hold the frames before it)\n";
    return 3;
  }
  return map_error.empty() ? 0 : 1;
}
