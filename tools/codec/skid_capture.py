"""Captures of the daemon's UDP traffic and the daemon's config, for the Python tools
(skid-identify, skid-record): pcap reading (tcpdump -w: micro- or nanosecond stamps; Ethernet,
Linux cooked, raw IPv4 or BSD loopback framing) down to the UDP datagrams with their addresses,
and the few keys of the daemon's YAML config they need. Python 3 standard library only
(python3-yaml for a config file).
"""
import math
import os
import struct
import sys

SYSTEM_CONFIG = "/etc/skid-nmpc/skid-nmpcd.yaml"
# The daemon's built-in defaults (src/app_config/app_config.hpp, skid/config.hpp) under any config.
DEFAULT_CONFIG = {"pose_port": 47601, "wheel_port": 47602, "command_port": 47603,
                  "wheel_radius_m": 0.5, "half_track_m": 0.95, "dead_zone_rad_s": 0.05}

class DataError(Exception):
    pass


class ConfigError(Exception):
    pass


def default_config_path(script, installed):
    """The daemon's config as skid-nmpcd finds it: for a script in the source tree (tools/, not
    installed) config/skid-nmpcd.yaml beside tools/, else /etc/skid-nmpc/skid-nmpcd.yaml; None
    when neither exists (the built-in defaults are used)."""
    here = os.path.dirname(os.path.abspath(script))
    tree = os.path.join(here, os.pardir, "config", "skid-nmpcd.yaml")
    if not installed and os.path.isfile(tree):
        return os.path.normpath(tree)
    return SYSTEM_CONFIG if os.path.isfile(SYSTEM_CONFIG) else None


def load_config(paths):
    """The keys skid-identify needs, from the daemon's config files applied in order over the
    built-in defaults: daemon.{pose,wheel,command}_port, platform.{wheel_radius_m, half_track_m,
    dead_zone_rad_s}. Other keys are the daemon's business (it validates them)."""
    cfg = dict(DEFAULT_CONFIG)
    if not paths:
        return cfg
    try:
        import yaml
    except ImportError:
        raise ConfigError("reading the config needs python3-yaml (apt-get install python3-yaml)")
    for path in paths:
        try:
            with open(path) as f:
                doc = yaml.safe_load(f)
        except OSError as e:
            raise ConfigError(f"{path}: {e.strerror}")
        except yaml.YAMLError as e:
            raise ConfigError(f"{path}: not YAML: {str(e).splitlines()[0]}")
        if doc is None:
            continue
        if not isinstance(doc, dict):
            raise ConfigError(f"{path}: must be a mapping of sections")
        for section, keys in (("daemon", ("pose_port", "wheel_port", "command_port")),
                              ("platform", ("wheel_radius_m", "half_track_m", "dead_zone_rad_s"))):
            sec = doc.get(section) or {}
            if not isinstance(sec, dict):
                raise ConfigError(f"{path}: {section}: must be a mapping")
            for k in keys:
                if k not in sec:
                    continue
                v = sec[k]
                if k.endswith("_port"):
                    if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 65535:
                        raise ConfigError(f"{path}: {section}.{k}: must be a port in [1, 65535], got {v!r}")
                elif isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                        or v < 0 or (v == 0 and k != "dead_zone_rad_s"):
                    raise ConfigError(f"{path}: {section}.{k}: must be a finite number > 0 "
                                      f"(>= 0 for the dead zone), got {v!r}")
                cfg[k] = v
    ports = [cfg[k] for k in ("pose_port", "wheel_port", "command_port")]
    if len(set(ports)) != 3:
        raise ConfigError(f"daemon.pose_port, wheel_port and command_port must differ, got {ports}")
    return cfg


def ipv4_text(a):
    return ".".join(str((a >> s) & 0xFF) for s in (24, 16, 8, 0))


def parse_senders(text):
    """--senders A,B,...: a set of IPv4 addresses as integers; ValueError names the bad one."""
    out = set()
    for part in text.split(","):
        bits = part.strip().split(".")
        if len(bits) != 4 or not all(b.isdigit() and int(b) <= 255 for b in bits):
            raise ValueError(f"not a dotted-quad IPv4 address: {part.strip()!r}")
        out.add(sum(int(b) << s for b, s in zip(bits, (24, 16, 8, 0))))
    return out


# ---------------------------------------------------------------------------------------------
# Capture reading

LINKTYPE_NULL, LINKTYPE_EN10MB, LINKTYPE_RAW, LINKTYPE_LINUX_SLL, LINKTYPE_IPV4 = 0, 1, 101, 113, 228


LINKTYPE_NULL, LINKTYPE_EN10MB, LINKTYPE_RAW, LINKTYPE_LINUX_SLL, LINKTYPE_IPV4 = 0, 1, 101, 113, 228


def _ip_payload(link, frame):
    """The IPv4 packet inside a link-layer frame, or None."""
    if link == LINKTYPE_EN10MB:
        if len(frame) < 14:
            return None
        off, ethertype = 12, struct.unpack_from(">H", frame, 12)[0]
        while ethertype == 0x8100 and len(frame) >= off + 6:  # 802.1Q tags
            off += 4
            ethertype = struct.unpack_from(">H", frame, off)[0]
        return frame[off + 2:] if ethertype == 0x0800 else None
    if link == LINKTYPE_LINUX_SLL:
        if len(frame) < 16 or struct.unpack_from(">H", frame, 14)[0] != 0x0800:
            return None
        return frame[16:]
    if link in (LINKTYPE_RAW, LINKTYPE_IPV4):
        return frame
    if link == LINKTYPE_NULL:
        if len(frame) < 4:
            return None
        family = struct.unpack_from("<I", frame, 0)[0]
        if family not in (2, 0x02000000):
            return None
        return frame[4:]
    return None


def _udp_payload(ip):
    """(source address, source port, destination port, payload) of a UDP/IPv4 packet, or None."""
    if ip is None or len(ip) < 20 or (ip[0] >> 4) != 4 or ip[9] != 17:
        return None
    ihl = (ip[0] & 0x0F) * 4
    flags_frag = struct.unpack_from(">H", ip, 6)[0]
    if flags_frag & 0x3FFF:  # a fragment: not one of ours (all datagrams are < 100 bytes)
        return None
    total = struct.unpack_from(">H", ip, 2)[0]
    udp = ip[ihl:total]
    if len(udp) < 8:
        return None
    sport, dport, n = struct.unpack_from(">HHH", udp, 0)
    src = struct.unpack_from(">I", ip, 12)[0]
    return (src, sport, dport, udp[8:n]) if 8 <= n <= len(udp) else None


def read_capture(path, prog):
    """[(t_s, (source address, source port, destination port, datagram bytes))] in file order.
    DataError for what is not a readable capture."""
    with open(path, "rb") as f:
        data = f.read()
    if len(data) < 24:
        raise DataError(f"{path}: not a pcap file (shorter than its header)")
    magic = data[:4]
    if magic in (b"\xd4\xc3\xb2\xa1", b"\x4d\x3c\xb2\xa1"):
        end = "<"
    elif magic in (b"\xa1\xb2\xc3\xd4", b"\xa1\xb2\x3c\x4d"):
        end = ">"
    elif magic == b"\x0a\x0d\x0d\x0a":
        raise DataError(f"{path}: pcapng is not read; write pcap (tcpdump -w, or editcap -F pcap)")
    else:
        raise DataError(f"{path}: not a pcap file (magic {magic.hex()})")
    nano = magic in (b"\x4d\x3c\xb2\xa1", b"\xa1\xb2\x3c\x4d")
    link = struct.unpack_from(end + "I", data, 20)[0] & 0x0FFFFFFF
    if link not in (LINKTYPE_NULL, LINKTYPE_EN10MB, LINKTYPE_RAW, LINKTYPE_LINUX_SLL, LINKTYPE_IPV4):
        raise DataError(f"{path}: link type {link} is not read (Ethernet, Linux cooked, raw IP, loopback)")
    out, off, truncated = [], 24, False
    rec = struct.Struct(end + "IIII")
    while off + 16 <= len(data):
        sec, frac, caplen, _ = rec.unpack_from(data, off)
        off += 16
        if off + caplen > len(data):
            truncated = True
            break
        udp = _udp_payload(_ip_payload(link, data[off:off + caplen]))
        if udp is not None:
            out.append((sec + frac * (1e-9 if nano else 1e-6), udp))
        off += caplen
    if truncated or off != len(data):
        print(f"{prog}: warning: {path} ends inside a record (capture cut short); "
              f"using the {len(out)} datagrams before it", file=sys.stderr)
    return out


