#!/usr/bin/python3
"""An example client of skid-nmpcd's operator interface (docs/operator.md, "Python").

Debian 12's python3-grpcio and python3-protobuf only: the messages come from the descriptor set
that the build writes (build/programs/operator_api/generated/skid_operator_v1.desc, or
`protoc --include_imports --descriptor_set_out=skid_operator_v1.desc operator.proto`), and
the calls go through grpc's generic API, so nothing is generated for Python.

    operator_client.py --descriptor D [--address HOST:PORT] [--token-file F] COMMAND ...
      status                         one JSON object
      watch [--rate HZ] [--count N]  one JSON object per line
      load CSV [--id ID] [--lease L] a local CSV (t,x,y[,alpha] or x,y[,alpha]) sent as points
      start|pause|resume|abort [--lease L]
      lease-acquire [--client NAME] [--take-over]   prints the lease id

Exit codes as skid-nmpcctl's: 69 unreachable, 65 INVALID_ARGUMENT, 77 PERMISSION_DENIED or
UNAUTHENTICATED, 75 FAILED_PRECONDITION, 70 any other error.
"""
import argparse
import csv
import json
import sys

import grpc
from google.protobuf import descriptor_pb2, descriptor_pool, json_format, message_factory

PACKAGE = "skid.operator.v1"
SERVICE = PACKAGE + ".Operator"
EXIT = {
    grpc.StatusCode.UNAVAILABLE: 69,
    grpc.StatusCode.DEADLINE_EXCEEDED: 69,
    grpc.StatusCode.INVALID_ARGUMENT: 65,
    grpc.StatusCode.PERMISSION_DENIED: 77,
    grpc.StatusCode.UNAUTHENTICATED: 77,
    grpc.StatusCode.FAILED_PRECONDITION: 75,
}


class Operator:
    """The service's methods as plain functions, built from the descriptor set."""

    def __init__(self, descriptor_path, address, token):
        with open(descriptor_path, "rb") as f:
            files = descriptor_pb2.FileDescriptorSet.FromString(f.read())
        self.pool = descriptor_pool.DescriptorPool()
        for proto in files.file:
            self.pool.Add(proto)
        self.channel = grpc.insecure_channel(address)
        self.metadata = [("authorization", "Bearer " + token)] if token else []
        self.service = self.pool.FindServiceByName(SERVICE)

    def message(self, name):
        descriptor = self.pool.FindMessageTypeByName(PACKAGE + "." + name)
        if hasattr(message_factory, "GetMessageClass"):  # protobuf >= 4.21
            return message_factory.GetMessageClass(descriptor)
        return message_factory.MessageFactory(self.pool).GetPrototype(descriptor)

    def _method(self, name, streaming=False):
        m = self.service.methods_by_name[name]
        reply = self.message(m.output_type.name)
        make = self.channel.unary_stream if streaming else self.channel.unary_unary
        return make("/%s/%s" % (SERVICE, name), request_serializer=lambda r: r.SerializeToString(),
                    response_deserializer=reply.FromString)

    def call(self, name, timeout_s=10.0, **fields):
        m = self.service.methods_by_name[name]
        request = self.message(m.input_type.name)(**fields)
        return self._method(name)(request, timeout=timeout_s, metadata=self.metadata)

    def watch(self, rate_hz):
        request = self.message("WatchRequest")(rate_hz=rate_hz)
        return self._method("Watch", streaming=True)(request, metadata=self.metadata)


def as_json(message):
    return json.dumps(json_format.MessageToDict(message, preserving_proto_field_name=True,
                                                including_default_value_fields=True),
                      separators=(",", ":"))


def read_points(op, path):
    points = op.message("Points")()
    with open(path, newline="") as f:
        rows = [r for r in csv.reader(f) if r and not r[0].lstrip().startswith("#")]
    header = [c.strip().lower() for c in rows[0]]
    if header not in (["t", "x", "y"], ["t", "x", "y", "alpha"], ["x", "y"], ["x", "y", "alpha"]):
        raise ValueError("%s: expected a header t,x,y[,alpha] or x,y[,alpha], got %s" % (path, rows[0]))
    points.timed = header[0] == "t"
    for line, row in enumerate(rows[1:], start=2):
        values = dict(zip(header, (float(v) for v in row)))
        p = points.point.add()
        p.x_m, p.y_m = values["x"], values["y"]
        if points.timed:
            p.t_s = values["t"]
        if "alpha" in values:
            p.alpha_rad = values["alpha"]
    return points


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--descriptor", required=True, help="skid_operator_v1.desc")
    parser.add_argument("--address", default="127.0.0.1:50051")
    parser.add_argument("--token-file")
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("status")
    w = sub.add_parser("watch")
    w.add_argument("--rate", type=float, default=10.0)
    w.add_argument("--count", type=int, default=0)
    load = sub.add_parser("load")
    load.add_argument("csv")
    load.add_argument("--id", default="")
    load.add_argument("--lease", default="")
    for name in ("start", "pause", "resume", "abort"):
        sub.add_parser(name).add_argument("--lease", default="")
    acquire = sub.add_parser("lease-acquire")
    acquire.add_argument("--client", default="operator_client.py")
    acquire.add_argument("--take-over", action="store_true")
    args = parser.parse_args()

    token = ""
    if args.token_file:
        with open(args.token_file) as f:
            token = f.readline().strip()
    op = Operator(args.descriptor, args.address, token)
    try:
        if args.command == "status":
            print(as_json(op.call("GetStatus")))
        elif args.command == "watch":
            stream = op.watch(args.rate)
            for n, status in enumerate(stream, start=1):
                print(as_json(status), flush=True)
                if args.count and n >= args.count:
                    stream.cancel()
                    break
        elif args.command == "load":
            reply = op.call("LoadMission", timeout_s=60.0, mission_id=args.id, lease_id=args.lease,
                            points=read_points(op, args.csv))
            print(as_json(reply))
        elif args.command == "lease-acquire":
            print(op.call("AcquireLease", client=args.client, take_over=args.take_over).lease_id)
        elif args.command == "start":
            print(as_json(op.call("Start", lease_id=args.lease)))
        else:
            print(as_json(op.call(args.command.capitalize(), lease_id=args.lease)))
    except grpc.RpcError as e:
        print("operator_client.py: %s: %s (%s)" % (args.command, e.details(), e.code().name),
              file=sys.stderr)
        return EXIT.get(e.code(), 70)
    return 0


if __name__ == "__main__":
    sys.exit(main())
