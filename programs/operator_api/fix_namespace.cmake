# protoc 3.21 (Debian 12) names the C++ namespace of package skid.operator.v1 `skid::operator`,
# a keyword, which does not compile; newer protoc appends an underscore. This script does the
# same to the generated files in place: skid::operator_::v1 (the wire names, the strings
# "skid.operator.v1.*", stay as they are). Run by the generating command with -DFILES=a;b;...
foreach(_f IN LISTS FILES)
  file(READ "${_f}" _text)
  string(REPLACE "::skid::operator::" "::skid::operator_::" _text "${_text}")
  string(REPLACE "namespace operator {" "namespace operator_ {" _text "${_text}")
  string(REPLACE "}  // namespace operator\n" "}  // namespace operator_\n" _text "${_text}")
  file(WRITE "${_f}" "${_text}")
endforeach()
