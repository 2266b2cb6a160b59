// Private to the core: the one wording of a bad parameter, "<section>.<key>: must be <what>,
// got <value>", shared by the Params::IsValid checks of the modules.
#pragma once
#include <cstdio>
#include <string>

namespace skid {

// Sets *error (when given) and returns false, so that a check reads `return param_error(...)`.
inline bool param_error(std::string* error, const char* section, const char* key, const char* what,
                        double value) {
  if (error) {
    char buf[256];
    std::snprintf(buf, sizeof(buf), "%s.%s: must be %s, got %g", section, key, what, value);
    *error = buf;
  }
  return false;
}

}  // namespace skid
