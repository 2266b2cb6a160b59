// The allow-list's entries and matching (daemon.allowed_senders; docs/safety.md, "Senders"): an
// address with an optional source port; with a port listed, another process on the same host
// (another source port) is a foreign sender. The config check names the bad entry.
#include <arpa/inet.h>
#include <gtest/gtest.h>

#include "app_config/app_config.hpp"

namespace skid {
namespace {

std::array<uint8_t, 4> v4(const char* a) {
  std::array<uint8_t, 4> b{};
  EXPECT_EQ(::inet_pton(AF_INET, a, b.data()), 1) << a;
  return b;
}
std::array<uint8_t, 16> v6(const char* a) {
  std::array<uint8_t, 16> b{};
  EXPECT_EQ(::inet_pton(AF_INET6, a, b.data()), 1) << a;
  return b;
}
std::vector<AllowedSender> list(std::initializer_list<const char*> entries) {
  std::vector<AllowedSender> out;
  for (const char* e : entries) {
    AllowedSender a;
    EXPECT_TRUE(parse_allowed_sender(e, &a)) << e;
    out.push_back(a);
  }
  return out;
}

TEST(AllowedSender, ParsesAddressesWithAndWithoutPort) {
  AllowedSender a;
  ASSERT_TRUE(parse_allowed_sender("10.0.0.5:5000", &a));
  EXPECT_FALSE(a.v6);
  EXPECT_EQ(a.port, 5000);
  ASSERT_TRUE(parse_allowed_sender("10.0.0.5", &a));
  EXPECT_EQ(a.port, 0) << "no port: any port";
  ASSERT_TRUE(parse_allowed_sender("[::1]:5000", &a));
  EXPECT_TRUE(a.v6);
  EXPECT_EQ(a.port, 5000);
  ASSERT_TRUE(parse_allowed_sender("::1", &a));
  EXPECT_TRUE(a.v6);
  EXPECT_EQ(a.port, 0);
  ASSERT_TRUE(parse_allowed_sender("[fe80::2]", &a));
  EXPECT_EQ(a.port, 0);
  for (const char* bad : {"", "10.0.0.5:", "10.0.0.5:0", "10.0.0.5:65536", "10.0.0.5:+80", "10.0.0.5:5x",
                          "10.0.0.5:123456", "010.0.0.5", "10.0.0.256", "host.example:80", "[::1", "[::1]5000",
                          "[::1]:", "[10.0.0.5]:80", "::1:5000x", "10.0.0.5:80:90", " 10.0.0.5"})
    EXPECT_FALSE(parse_allowed_sender(bad, &a)) << "'" << bad << "'";
}

TEST(AllowedSender, PortListedMeansOnlyThatPort) {
  const auto l = list({"10.0.0.5:5000"});
  EXPECT_TRUE(sender_allowed(l, false, v4("10.0.0.5").data(), 5000));
  EXPECT_FALSE(sender_allowed(l, false, v4("10.0.0.5").data(), 5001)) << "same host, another port";
  EXPECT_FALSE(sender_allowed(l, false, v4("10.0.0.6").data(), 5000)) << "another host, same port";
}

TEST(AllowedSender, AddressOnlyMeansAnyPortAndEmptyMeansAnySender) {
  const auto l = list({"10.0.0.5", "127.0.0.1:47000"});
  EXPECT_TRUE(sender_allowed(l, false, v4("10.0.0.5").data(), 1));
  EXPECT_TRUE(sender_allowed(l, false, v4("10.0.0.5").data(), 65535));
  EXPECT_TRUE(sender_allowed(l, false, v4("127.0.0.1").data(), 47000));
  EXPECT_FALSE(sender_allowed(l, false, v4("127.0.0.1").data(), 47001));
  EXPECT_FALSE(sender_allowed(l, false, v4("127.0.0.2").data(), 47000));
  EXPECT_TRUE(sender_allowed({}, false, v4("192.168.7.7").data(), 9));
}

TEST(AllowedSender, FamiliesDoNotMix) {
  const auto l = list({"[::1]:5000", "127.0.0.1"});
  EXPECT_TRUE(sender_allowed(l, true, v6("::1").data(), 5000));
  EXPECT_FALSE(sender_allowed(l, true, v6("::1").data(), 5001));
  EXPECT_FALSE(sender_allowed(l, true, v6("::ffff:127.0.0.1").data(), 5000));
  EXPECT_TRUE(sender_allowed(l, false, v4("127.0.0.1").data(), 5000));
  // An IPv4 sender whose first bytes happen to equal an IPv6 entry's is not that entry.
  const auto z = list({"[::]:5000"});
  EXPECT_FALSE(sender_allowed(z, false, v4("0.0.0.0").data(), 5000));
}

TEST(AllowedSender, ConfigCheckNamesTheBadEntry) {
  AppConfig c;
  std::string err;
  ASSERT_TRUE(apply_config_yaml("daemon: {allowed_senders: ['10.0.0.5:5000', '[::1]:5000', 10.0.0.6]}", &c, &err))
      << err;
  EXPECT_EQ(c.daemon.allowed_senders.size(), 3u);
  AppConfig bad;
  EXPECT_FALSE(apply_config_yaml("daemon: {allowed_senders: [10.0.0.5, '10.0.0.6:99999']}", &bad, &err));
  EXPECT_NE(err.find("daemon.allowed_senders[1]: must be an IP address with an optional port"), std::string::npos)
      << err;
  EXPECT_NE(err.find("'10.0.0.6:99999'"), std::string::npos) << err;
  EXPECT_FALSE(apply_config_yaml("simulator: {allowed_senders: ['[::1]:x']}", &bad, &err));
  EXPECT_NE(err.find("simulator.allowed_senders[0]"), std::string::npos) << err;
}

}  // namespace
}  // namespace skid
