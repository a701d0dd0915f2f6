#include "kinect_vo/ros/vo_params.h"

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <cstring>

namespace kinect_vo {
namespace {

// A parameter's value as a schema value; false for arrays, structs and the other XmlRpc types.
bool toVoValue(XmlRpc::XmlRpcValue& value, VoValue& out) {
  switch (value.getType()) {
    case XmlRpc::XmlRpcValue::TypeBoolean:
      out = static_cast<bool>(value);
      return true;
    case XmlRpc::XmlRpcValue::TypeInt:
      out = static_cast<std::int64_t>(static_cast<int>(value));
      return true;
    case XmlRpc::XmlRpcValue::TypeDouble:
      out = static_cast<double>(value);
      return true;
    case XmlRpc::XmlRpcValue::TypeString:
      out = static_cast<std::string>(value);
      return true;
    default:
      return false;
  }
}

}  // namespace

std::string makeDirectories(const std::string& path) {
  if (path.empty()) return "empty directory name";
  std::string partial;
  std::size_t start = 0;
  while (start <= path.size()) {
    const std::size_t end = std::min(path.find('/', start), path.size());
    partial = path.substr(0, end);
    if (!partial.empty() && ::mkdir(partial.c_str(), 0755) != 0 && errno != EEXIST)
      return "cannot create '" + partial + "': " + std::strerror(errno);
    start = end + 1;
  }
  struct stat st;
  if (::stat(path.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) return "'" + path + "' is not a directory";
  return {};
}

bool isNodeletParameter(const std::string& section, const std::string& key) {
  return section == "backend" && key == "inline";
}

std::string readVoConfig(const ros::NodeHandle& pnh, VoConfig& config) {
  return readVoConfig([&pnh](const std::string& name, XmlRpc::XmlRpcValue& value) { return pnh.getParam(name, value); },
                      config);
}

std::string readVoConfig(const ParameterLookup& lookup, VoConfig& config) {
  config = VoConfig::defaults();  // also what runs when the parameters are wrong
  std::string source = "default";
  XmlRpc::XmlRpcValue value;
  if (lookup("config", value)) {
    if (value.getType() != XmlRpc::XmlRpcValue::TypeString) return "~config must be a string";
    source = static_cast<std::string>(value);
  }
  VoConfig c = VoConfig::defaults();  // a file without `base:` overrides the default, as in kinect_vo_offline
  if (source.find('/') != std::string::npos || source.find(".yaml") != std::string::npos) {
    const std::string error = loadVoConfig(source, c);
    if (!error.empty()) return error;
  } else if (!VoConfig::byName(source, c)) {
    return "unknown configuration '" + source + "' (default, thesis, or a YAML file path)";
  }
  // Every parameter in a section's namespace must be a key: a typo is an error, not a silent default.
  for (const std::string& section : voSections()) {
    XmlRpc::XmlRpcValue keys;
    if (!lookup(section, keys)) continue;
    if (keys.getType() != XmlRpc::XmlRpcValue::TypeStruct) return "~" + section + " must be a namespace of keys";
    for (auto& entry : keys) {
      if (isNodeletParameter(section, entry.first)) continue;
      const VoKey* key = findVoKey(section, entry.first);
      if (!key) return "unknown parameter ~" + section + "/" + entry.first;
      VoValue v;
      if (!toVoValue(entry.second, v)) return "~" + key->path() + ": expected a " + key->typeName();
      const std::string error = key->set(c, v);
      if (!error.empty()) return "~" + error;
    }
  }
  const std::string invalid = c.validate();
  if (!invalid.empty()) return invalid;
  config = c;
  return {};
}

std::string applyReconfigure(const dynamic_reconfigure::Config& values, VoConfig& config) {
  VoConfig next = config;
  auto apply = [&next](const std::string& parameter, const VoValue& value) -> std::string {
    const VoKey* key = findLiveVoKey(parameter);
    if (!key) return "parameter " + parameter + " has no VO configuration key";
    VoValue v = value;
    // A choice in a .cfg is an int_t enum whose values are the choices' indices.
    if (key->type == VoType::kChoice && std::holds_alternative<std::int64_t>(value)) {
      const std::int64_t index = std::get<std::int64_t>(value);
      if (index < 0 || index >= static_cast<std::int64_t>(key->choices.size()))
        return key->path() + ": no choice " + std::to_string(index);
      v = key->choices[static_cast<std::size_t>(index)];
    }
    return key->set(next, v);
  };
  std::string error;
  for (const auto& p : values.bools)
    if (error.empty()) error = apply(p.name, VoValue(static_cast<bool>(p.value)));
  for (const auto& p : values.ints)
    if (error.empty()) error = apply(p.name, VoValue(static_cast<std::int64_t>(p.value)));
  for (const auto& p : values.doubles)
    if (error.empty()) error = apply(p.name, VoValue(p.value));
  for (const auto& p : values.strs)
    if (error.empty()) error = apply(p.name, VoValue(p.value));
  if (error.empty()) error = next.validate();
  if (error.empty()) config = next;
  return error;
}

void toReconfigure(const VoConfig& config, dynamic_reconfigure::Config& values) {
  for (auto& p : values.bools)
    if (const VoKey* key = findLiveVoKey(p.name); key && key->type == VoType::kBool)
      p.value = std::get<bool>(key->get(config));
  for (auto& p : values.ints) {
    const VoKey* key = findLiveVoKey(p.name);
    if (!key) continue;
    const VoValue v = key->get(config);
    if (key->type == VoType::kInt) {
      p.value = static_cast<int>(std::get<std::int64_t>(v));
    } else if (key->type == VoType::kChoice) {
      for (std::size_t i = 0; i < key->choices.size(); ++i)
        if (key->choices[i] == std::get<std::string>(v)) p.value = static_cast<int>(i);
    }
  }
  for (auto& p : values.doubles)
    if (const VoKey* key = findLiveVoKey(p.name); key && key->type == VoType::kReal)
      p.value = std::get<double>(key->get(config));
  for (auto& p : values.strs)
    if (const VoKey* key = findLiveVoKey(p.name); key && key->type == VoType::kChoice)
      p.value = std::get<std::string>(key->get(config));
}

}  // namespace kinect_vo
