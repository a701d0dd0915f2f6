#pragma once
// Reads the visual odometry configuration from a nodelet's private parameters.

#include <functional>
#include <string>

#include <dynamic_reconfigure/Config.h>
#include <octomap_sink/safe_files.h>
#include <ros/node_handle.h>
#include <xmlrpcpp/XmlRpcValue.h>

#include "kinect_vo/vo_config.h"
#include "kinect_vo/vo_schema.h"

namespace kinect_vo {

/// Builds `config` from the private parameters of `pnh`: `config` (a named configuration, "default" or
/// "thesis", or the path of a YAML file in loadVoConfig's schema, read over "default" like kinect_vo_offline
/// --config; default "default"), then every key of the schema (vo_schema.h) that is set, as `<section>/<key>`
/// (`ransac/min_iterations`, `contrast/clahe`; the lists with units are in config/nodelets.yaml). A parameter
/// of the wrong type, an unknown key in a section's namespace or an invalid result is an error. Returns an empty string
/// on success, else why not (`config` is then the default configuration, what the nodelets run after logging the
/// error).
std::string readVoConfig(const ros::NodeHandle& pnh, VoConfig& config);

/// True for the nodelets' own parameters that sit in a schema section's namespace without being configuration keys
/// (readVoConfig skips them): backend/inline (the pose estimator's TrackerParams::backend_inline,
/// config/nodelets.yaml).
bool isNodeletParameter(const std::string& section, const std::string& key);

/// Looks a private parameter up by its relative name; false when it is not set.
using ParameterLookup = std::function<bool(const std::string& name, XmlRpc::XmlRpcValue& value)>;
/// readVoConfig on any parameter source (the nodelets pass the node handle's getParam; tests a map).
std::string readVoConfig(const ParameterLookup& lookup, VoConfig& config);

/// Sets the keys behind every parameter of a dynamic_reconfigure message (each is a schema key's `live`
/// name; a choice key is the enum's index, or its name as a string) in a copy of `config`, validates it and
/// stores it in `config`. Returns why not (a parameter without a key, an invalid result); `config` is then
/// untouched.
std::string applyReconfigure(const dynamic_reconfigure::Config& values, VoConfig& config);
/// Writes the value of `config` into every parameter of `values` that has a key (the reverse of the above).
void toReconfigure(const VoConfig& config, dynamic_reconfigure::Config& values);

/// The same on a generated `<Name>Config` (cfg/*.cfg); a reconfigure handler is then a few lines.
template <class LiveConfig>
std::string applyReconfigure(const LiveConfig& values, VoConfig& config) {
  dynamic_reconfigure::Config message;
  values.__toMessage__(message);
  return applyReconfigure(message, config);
}
template <class LiveConfig>
void toReconfigure(const VoConfig& config, LiveConfig& values) {
  dynamic_reconfigure::Config message;
  values.__toMessage__(message);
  toReconfigure(config, message);
  values.__fromMessage__(message);
}

/// One reconfigure request of a nodelet, through the schema: `values` applied to a copy of `config`. Refused:
/// `values` get the running settings back, `refused` says why, false. Nothing changed: false, both strings empty.
/// Else `config` takes the new settings, `changes` lists them ("ransac/min_iterations 20 -> 30"), true.
template <class LiveConfig>
bool applyLiveChanges(LiveConfig& values, VoConfig& config, std::string& refused, std::string& changes) {
  VoConfig next = config;
  refused = applyReconfigure(values, next);
  if (!refused.empty()) {
    toReconfigure(config, values);
    return false;
  }
  changes = describeChanges(config, next);
  if (changes.empty()) return false;
  config = next;
  return true;
}

/// The default of the `output_directory` parameter, the same for every save service (octomap_sink/safe_files.h).
using octomap_sink::defaultOutputDirectory;

/// Creates `path` and its missing parents (mode 0755); empty on success or if it is a directory already,
/// else the reason.
std::string makeDirectories(const std::string& path);

}  // namespace kinect_vo
