// kinect_vo_config: prints a VO configuration with every key (a named one or a YAML file over the default),
// checks a YAML file, and regenerates the documentation that the schema (include/kinect_vo/vo_schema.h) defines:
// config/default.yaml, config/thesis.yaml and the key lists of config/nodelets.yaml.

#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include <octomap_sink/safe_files.h>

#include "kinect_vo/vo_config.h"
#include "kinect_vo/vo_schema.h"

namespace {

const char* kUsage =
    "usage: kinect_vo_config NAME|FILE.yaml   print the configuration (\"default\", \"thesis\", or a file loaded\n"
    "                                         over \"default\") with every key, or the reason it is invalid\n"
    "       kinect_vo_config --write-docs DIR  rewrite DIR/default.yaml, DIR/thesis.yaml and the generated key\n"
    "                                         lists of DIR/nodelets.yaml (DIR: kinect_vo/config) from the schema\n";

bool readText(const std::string& path, std::string& text) {
  std::ifstream in(path);
  if (!in) return false;
  std::ostringstream s;
  s << in.rdbuf();
  text = s.str();
  return true;
}

bool writeText(const std::string& path, const std::string& text) {
  // The project's one writer: a temporary file beside the target, flushed and renamed over it.
  const std::string error = octomap_sink::writeFileAtomically(path, text);
  if (!error.empty())
    std::cerr << "kinect_vo_config: cannot write " << path << ": " << error << "\n";
  else
    std::cout << "wrote " << path << "\n";
  return error.empty();
}

int writeDocs(const std::string& dir) {
  std::string nodelets;
  if (!readText(dir + "/nodelets.yaml", nodelets)) {
    std::cerr << "kinect_vo_config: cannot read " << dir << "/nodelets.yaml\n";
    return 1;
  }
  std::string error;
  const std::string regenerated = kinect_vo::regenerateVoParameterDocs(nodelets, error);
  if (!error.empty()) {
    std::cerr << "kinect_vo_config: " << dir << "/nodelets.yaml: " << error << "\n";
    return 1;
  }
  const bool ok = writeText(dir + "/default.yaml", kinect_vo::toYaml(kinect_vo::VoConfig::defaults())) &
                  writeText(dir + "/thesis.yaml", kinect_vo::toYaml(kinect_vo::VoConfig::thesis())) &
                  writeText(dir + "/nodelets.yaml", regenerated);
  return ok ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string first = argc > 1 ? argv[1] : "";
  if (argc == 3 && first == "--write-docs") return writeDocs(argv[2]);
  if (argc != 2 || first == "-h" || first == "--help") {
    std::cerr << kUsage;
    return argc == 2 ? 0 : 2;
  }
  kinect_vo::VoConfig config;
  if (!kinect_vo::VoConfig::byName(first, config)) {
    config = kinect_vo::VoConfig::defaults();
    const std::string error = kinect_vo::loadVoConfig(first, config);
    if (!error.empty()) {
      std::cerr << "kinect_vo_config: " << error << "\n";
      return 1;
    }
  }
  std::cout << kinect_vo::toYaml(config);
  return 0;
}
