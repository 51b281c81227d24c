"""``footfall keys DIR``: make CURVE certificates for a server and its clients."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from footfall.server import transport


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``footfall keys``."""
    parser.description = (
        "Make CURVE certificates: DIR/server.key(_secret) for the server, "
        "DIR/client.key(_secret) (or NAME.key for each --client), and DIR/authorized/ "
        "with the public keys the server accepts. Give clients and viewers DIR/server.key "
        "plus their own pair; keep the *_secret files private. Existing keys are kept."
    )
    parser.add_argument("directory", type=Path, metavar="DIR", help="folder to fill")
    parser.add_argument(
        "--client",
        action="append",
        metavar="NAME",
        help="name of a client pair to make (repeatable; default: one named 'client')",
    )


def run(args: argparse.Namespace) -> int:
    """Create the keys; 2 on a bad name or an unwritable folder."""
    clients = tuple(args.client or ("client",))
    try:
        created = transport.make_keys(args.directory, clients)
    except ValueError as error:
        print(f"footfall keys: {error}", file=sys.stderr)
        return 2
    except OSError as error:
        print(f"footfall keys: cannot write {args.directory}: {error.strerror}", file=sys.stderr)
        return 2
    for path in created:
        print(f"wrote {path}")
    if not created:
        print(f"all keys already exist in {args.directory}")
    print(
        f"server: footfall server --curve {args.directory}\n"
        f"client: footfall client --curve {args.directory} ... "
        "(needs server.key and client.key_secret)"
    )
    return 0
