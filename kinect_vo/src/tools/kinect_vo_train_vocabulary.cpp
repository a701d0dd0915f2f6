// Trains the loop detector's binary vocabulary (binary_vocabulary.h) on the ORB features of TUM-format
// directories, extracted by the project's own front-end, so the words are those of the descriptors the VO makes.

#include <chrono>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "kinect_vo/binary_vocabulary.h"
#include "kinect_vo/feature_frontend.h"
#include "kinect_vo/tum_dataset.h"
#include "kinect_vo/vo_config.h"

namespace {

const char* const kUsage =
    "usage: kinect_vo_train_vocabulary --out FILE [options] DATASET_DIR [DATASET_DIR ...]\n"
    "  Extracts ORB features with the front-end of a configuration from TUM-format directories and trains a\n"
    "  k-majority vocabulary tree with idf weights on them.\n"
    "  --out FILE         vocabulary file to write (binary, see binary_vocabulary.h)\n"
    "  --preset NAME      configuration whose front-end extracts the features: default (default) or thesis\n"
    "  --branching K      children per node (default 10)\n"
    "  --depth L          levels (default 4)\n"
    "  --iterations N     k-majority rounds per node at most (default 15)\n"
    "  --every N          use every N-th frame of each directory (default 1)\n"
    "  --first N          start at frame N of each directory (default 0)\n"
    "  --max-frames N     at most N frames per directory after --first (default all)\n"
    "  --seed N           seeding of the clustering (default 1)\n";

bool parseInt(const char* text, int minimum, int& value) {
  char* end = nullptr;
  const long v = std::strtol(text, &end, 10);
  if (end == text || *end != '\0' || v < minimum || v > 1000000000L) return false;
  value = static_cast<int>(v);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out, preset = "default";
  std::vector<std::string> dirs;
  kinect_vo::VocabularyParams params;
  int every = 1, first = 0, max_frames = -1, seed = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    bool ok = true;
    if (a == "-h" || a == "--help") {
      std::cout << kUsage;
      return 0;
    } else if (a == "--out" && has_value) {
      out = argv[++i];
    } else if (a == "--preset" && has_value) {
      preset = argv[++i];
    } else if (a == "--branching" && has_value) {
      ok = parseInt(argv[++i], 2, params.branching);
    } else if (a == "--depth" && has_value) {
      ok = parseInt(argv[++i], 1, params.depth);
    } else if (a == "--iterations" && has_value) {
      ok = parseInt(argv[++i], 1, params.max_iterations);
    } else if (a == "--every" && has_value) {
      ok = parseInt(argv[++i], 1, every);
    } else if (a == "--first" && has_value) {
      ok = parseInt(argv[++i], 0, first);
    } else if (a == "--max-frames" && has_value) {
      ok = parseInt(argv[++i], 1, max_frames);
    } else if (a == "--seed" && has_value) {
      ok = parseInt(argv[++i], 0, seed);
    } else if (!a.empty() && a[0] == '-') {
      std::cerr << "kinect_vo_train_vocabulary: unknown option or missing value: " << a << "\n" << kUsage;
      return 2;
    } else {
      dirs.push_back(a);
    }
    if (!ok) {
      std::cerr << "kinect_vo_train_vocabulary: bad value for " << a << "\n" << kUsage;
      return 2;
    }
  }
  params.seed = static_cast<std::uint32_t>(seed);
  if (out.empty() || dirs.empty()) {
    std::cerr << kUsage;
    return 2;
  }
  kinect_vo::VoConfig config;
  if (!kinect_vo::VoConfig::byName(preset, config)) {
    std::cerr << "kinect_vo_train_vocabulary: unknown preset '" << preset << "' (default, thesis)\n";
    return 2;
  }
  if (config.features.detector != kinect_vo::DetectorType::kOrb) {
    std::cerr << "kinect_vo_train_vocabulary: the vocabulary is for ORB descriptors; preset '" << preset << "' uses "
              << kinect_vo::toString(config.features.detector) << "\n";
    return 2;
  }

  kinect_vo::FeatureFrontend frontend(config);
  std::vector<cv::Mat> images;
  std::size_t descriptors = 0;
  for (const std::string& dir : dirs) {
    kinect_vo::TumDataset dataset;
    const std::string problem = dataset.open(dir);
    if (!problem.empty()) {
      std::cerr << "kinect_vo_train_vocabulary: " << problem << "\n";
      return 2;
    }
    std::size_t used = 0;
    for (std::size_t f = static_cast<std::size_t>(first); f < dataset.size(); f += static_cast<std::size_t>(every)) {
      if (max_frames >= 0 && (f - first) >= static_cast<std::size_t>(max_frames)) break;
      kinect_vo::RgbdFrame frame;
      const std::string load_problem = dataset.load(f, frame);
      if (!load_problem.empty()) {
        std::cerr << "kinect_vo_train_vocabulary: " << dir << " frame " << f << " skipped: " << load_problem << "\n";
        continue;
      }
      kinect_vo::FrameFeatures features;
      frontend.process(frame, features);
      if (!features.problem.empty() || features.features.descriptors.empty()) continue;
      images.push_back(features.features.descriptors.clone());
      descriptors += static_cast<std::size_t>(images.back().rows);
      ++used;
    }
    std::cerr << "kinect_vo_train_vocabulary: " << dir << ": " << used << " frames\n";
  }

  const auto start = std::chrono::steady_clock::now();
  kinect_vo::BinaryVocabulary vocabulary;
  std::string problem = vocabulary.train(images, params);
  if (!problem.empty()) {
    std::cerr << "kinect_vo_train_vocabulary: " << problem << "\n";
    return 1;
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  problem = vocabulary.save(out);
  if (!problem.empty()) {
    std::cerr << "kinect_vo_train_vocabulary: " << problem << "\n";
    return 1;
  }
  std::cout << "trained on " << images.size() << " frames, " << descriptors << " descriptors (preset " << preset
            << "): k " << params.branching << ", L " << params.depth << ", " << vocabulary.nodeCount() - 1 << " nodes, "
            << vocabulary.wordCount() << " words, " << seconds << " s; wrote " << out << " ("
            << vocabulary.serialize().size() << " bytes)\n";
  return 0;
}
