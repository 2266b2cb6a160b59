// One name table per enum: to_string, parse and the list of names for errors and --help all read
// the same table, so config, CLI, logs and JSON spell a value the same way. A table is a
// specialisation of EnumNames<E> next to the enum (or in skid/names.hpp for the core's enums):
//   template <> struct EnumNames<Integrator> {
//     static constexpr EnumName<Integrator> kTable[] = {{Integrator::kEuler, "euler"}, ...};
//   };
#pragma once
#include <cstddef>
#include <string>
#include <vector>

namespace skid {

template <typename E>
struct EnumName {
  E value;
  const char* name;
};

template <typename E>
struct EnumNames;  // specialise with `static constexpr EnumName<E> kTable[]`

// The table's name of v; "unknown" for a value without one.
template <typename E>
const char* enum_name(E v) {
  for (const auto& e : EnumNames<E>::kTable)
    if (e.value == v) return e.name;
  return "unknown";
}

// True and *out set when text is one of the table's names (exact match).
template <typename E>
bool parse_enum(const std::string& text, E* out) {
  for (const auto& e : EnumNames<E>::kTable) {
    if (text == e.name) {
      *out = e.value;
      return true;
    }
  }
  return false;
}

// Every name in table order, e.g. "euler | rk4" for error messages and help texts.
template <typename E>
std::string enum_names_list(const char* separator = " | ") {
  std::string all;
  for (const auto& e : EnumNames<E>::kTable) {
    if (!all.empty()) all += separator;
    all += e.name;
  }
  return all;
}

template <typename E>
std::vector<std::string> enum_names() {
  std::vector<std::string> v;
  for (const auto& e : EnumNames<E>::kTable) v.emplace_back(e.name);
  return v;
}

}  // namespace skid
