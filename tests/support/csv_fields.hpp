// Comma-separated fields of one CSV line (a trailing newline dropped): the closed-loop tests read
// skid::run_closed_loop's per-cycle log (skid::closed_loop_csv_header()) with it. Header-only.
#pragma once
#include <cstddef>
#include <string>
#include <vector>

inline std::vector<std::string> csv_fields(std::string line) {
  if (!line.empty() && line.back() == '\n') line.pop_back();
  std::vector<std::string> out;
  std::size_t start = 0;
  for (std::size_t c; (c = line.find(',', start)) != std::string::npos; start = c + 1)
    out.push_back(line.substr(start, c - start));
  out.push_back(line.substr(start));
  return out;
}
