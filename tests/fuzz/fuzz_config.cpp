// libFuzzer target: the configuration loader (src/config/config.cpp) on arbitrary YAML text, then
// the
// whole-configuration validation. Any exception escaping, crash or sanitizer report is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "app_config/app_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  skid::AppConfig config;
  std::string error;
  if (skid::apply_config_yaml(text, &config, &error)) {
    error.clear();
    (void)skid::validate(config, &error);
  }
  return 0;
}
