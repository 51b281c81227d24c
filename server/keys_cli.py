"""``footfall keys DIR``: make CURVE certificates for a server and its clients."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from footfall.server import transport


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``footfall keys``."""
    parser.description = (
        "Make CURVE certificates: DIR/server.key(_secret) for the server, one pair per "
        "operator (--client NAME: NAME.key(_secret), allow-listed in DIR/authorized/, a key "
        "that speaks for the user NAME only) and per viewer or probe (--viewer NAME, "
        "allow-listed in DIR/authorized-viewers/: operator motion is personal data, a viewer "
        "not listed there gets nothing). Give each client and viewer DIR/server.key plus its "
        "own pair; keep the *_secret files private. Existing keys are kept."
    )
    parser.add_argument("directory", type=Path, metavar="DIR", help="folder to fill")
    parser.add_argument(
        "--client",
        action="append",
        metavar="NAME",
        help="an operator's name: the user its key may publish as (repeatable; default: "
        "one named 'client')",
    )
    parser.add_argument(
        "--viewer",
        action="append",
        metavar="NAME",
        help="a viewer's or probe's pair to make (repeatable; default: one named 'viewer')",
    )


def run(args: argparse.Namespace) -> int:
    """Create the keys; 2 on a bad name or an unwritable folder."""
    clients = tuple(args.client or ("client",))
    viewers = tuple(args.viewer or (transport.DEFAULT_VIEWER_KEY,))
    try:
        created = transport.make_keys(args.directory, clients, viewers)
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
        f"client: footfall client --curve {args.directory} --user {clients[0]} ... "
        f"(needs server.key and {clients[0]}.key_secret)\n"
        f"viewer: footfall viewer --curve {args.directory} --key {viewers[0]} ... "
        f"(needs server.key and {viewers[0]}.key_secret)"
    )
    return 0
