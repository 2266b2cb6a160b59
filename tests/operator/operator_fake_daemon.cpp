// The operator interface against the fake loop as a process, for clients in other languages
// (tests/operator/python_client_test.py): prints "port N", serves until stdin closes.
#include <cstdio>
#include <iostream>
#include <string>

#include "operator/fake_loop.hpp"
#include "skid-nmpcd/operator/operator_server.hpp"

int main() {
  skid::AppConfig config;
  config.operator_interface.listen = "127.0.0.1:0";
  skid::OperatorLink link;
  skid::test::FakeLoop loop(&link);
  skid::OperatorServer server(config, &link, nullptr, true, skid::test::fake_mission_factory());
  std::string error;
  if (!server.start(&error)) {
    std::fprintf(stderr, "operator_fake_daemon: %s\n", error.c_str());
    return 71;
  }
  std::printf("port %d\n", server.port());
  std::fflush(stdout);
  std::string line;
  while (std::getline(std::cin, line)) {
  }
  loop.stop();
  server.stop();
  return 0;
}
