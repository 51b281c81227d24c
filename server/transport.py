"""ZeroMQ endpoints, default ports, socket options and CURVE keys of Footfall.

Ports (one base port ``P``, default ``DEFAULT_PORT`` = 5570, all TCP):

====================  ========  ==================================================
socket                port      pattern
====================  ========  ==================================================
ingest                P         clients (DEALER) -> server (ROUTER): ClientMessage;
                                the server answers on the same socket with
                                ServerMessage (skeleton requests, rejections)
scene                 P + 1     server (XPUB) -> viewers (SUB): two topics,
                                ``b"scene"`` full SceneState at the fixed rate,
                                ``b"update"`` states received since the last send
control               P + 2     probe (DEALER/REQ) -> server (ROUTER):
                                ControlRequest / ControlReply
====================  ========  ==================================================

Every command takes ``--server HOST[:PORT]`` (``PORT`` the base port), or
binds on ``--bind HOST --port PORT`` for the server, and defaults to
``127.0.0.1:5570`` so that server, clients, viewers and probe on one machine
meet without flags.

CURVE (``footfall keys DIR``, then ``--curve DIR`` everywhere): ``DIR`` holds
``server.key`` / ``server.key_secret`` (the server's pair; the public half goes
to every client and viewer), one pair per operator (``NAME.key`` /
``NAME.key_secret``, ``footfall keys DIR --client NAME``) and per viewer
(``--viewer NAME``), ``authorized/`` (the operators' public keys the server
accepts on the ingest socket) and ``authorized-viewers/`` (the viewers' and
probes' keys it accepts on the scene and control sockets). Each key of
``authorized/`` speaks for one operator, the name of its file: a state,
skeleton or heartbeat for another user from that key is refused
(``impersonation``). Operator motion is personal data, so a viewer whose key
is not in ``authorized-viewers/`` gets nothing.
"""

from __future__ import annotations

import logging
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

import zmq
import zmq.auth
from zmq.auth.thread import ThreadAuthenticator

DEFAULT_HOST = "127.0.0.1"
"""Where everything meets without flags: this machine."""
DEFAULT_PORT = 5570
"""Base port: ingest. The scene is ``DEFAULT_PORT + 1``, control ``+ 2``."""
SCENE_PORT_OFFSET = 1
CONTROL_PORT_OFFSET = 2

SCENE_TOPIC = b"scene"
"""Topic frame of full scenes (every live avatar) at the fixed scene rate."""
UPDATE_TOPIC = b"update"
"""Topic frame of update batches: every state accepted since the last send."""

MAX_MESSAGE_BYTES = 256 * 1024
"""Application cap on one client frame; larger ones are rejected as ``oversized``."""
TRANSPORT_MAX_MESSAGE_BYTES = 4 * 1024 * 1024
"""ZeroMQ ``MAXMSGSIZE`` of the server's inbound sockets: a peer sending more
is disconnected by ZeroMQ before the frame is ever buffered whole."""

SERVER_PUBLIC_KEY = "server.key"
SERVER_SECRET_KEY = "server.key_secret"
CLIENT_PUBLIC_KEY = "client.key"
CLIENT_SECRET_KEY = "client.key_secret"
AUTHORIZED_DIR = "authorized"
AUTHORIZED_VIEWERS_DIR = "authorized-viewers"
DEFAULT_VIEWER_KEY = "viewer"
"""The viewer pair ``footfall keys`` makes by default, and viewers and probes use."""

CLIENTS_DOMAIN = "footfall-clients"
"""ZAP domain of the ingest socket: client keys must be in ``authorized/``."""
VIEWERS_DOMAIN = "footfall-viewers"
"""ZAP domain of the scene and control sockets: keys must be in ``authorized-viewers/``."""

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class ServerAddress:
    """Where a server listens, as seen by clients, viewers and probes.

    Attributes:
        host: Host name or IP address.
        port: Base (ingest) port.
    """

    host: str = DEFAULT_HOST
    port: int = DEFAULT_PORT

    @property
    def ingest(self) -> str:
        """Endpoint of the ingest socket (clients)."""
        return tcp_endpoint(self.host, self.port)

    @property
    def scene(self) -> str:
        """Endpoint of the scene socket (viewers)."""
        return tcp_endpoint(self.host, self.port + SCENE_PORT_OFFSET)

    @property
    def control(self) -> str:
        """Endpoint of the control socket (probe)."""
        return tcp_endpoint(self.host, self.port + CONTROL_PORT_OFFSET)


def tcp_endpoint(host: str, port: int) -> str:
    """``tcp://HOST:PORT``, with an IPv6 literal host in brackets (``tcp://[::1]:5570``)."""
    bare = host.removeprefix("[").removesuffix("]")
    return f"tcp://[{bare}]:{port}" if ":" in bare else f"tcp://{bare}:{port}"


def prepare_socket(socket: zmq.Socket, endpoint: str) -> None:
    """Enable IPv6 on ``socket`` when ``endpoint`` names a bracketed IPv6 host.

    ZeroMQ sockets are IPv4-only by default: without ``zmq.IPV6`` a bind or
    connect to ``tcp://[::1]:PORT`` fails. IPv4 endpoints leave the socket as it is.
    """
    if endpoint.startswith("tcp://["):
        socket.setsockopt(zmq.IPV6, 1)


_HOST_NAME = re.compile(r"[A-Za-z0-9._*-]+")
"""A host name, an IPv4 address or ``*`` (ZeroMQ refuses spaces, slashes, ...)."""
_IPV6_LITERAL = re.compile(r"[0-9A-Fa-f:.]+")
"""What may stand between the brackets of ``[IPv6]:PORT``."""


def parse_server(spec: str | None) -> ServerAddress:
    """Parse ``HOST[:PORT]`` (or ``tcp://HOST:PORT``); ``None``/empty is the default.

    Raises:
        ValueError: For an empty or malformed host (a space, a slash, ...:
            ZeroMQ would refuse the endpoint) or a port that is not an integer
            in 1..65533 (the scene and control ports follow it).
    """
    if spec is None or spec.strip() == "":
        return ServerAddress()
    text = spec.strip().removeprefix("tcp://")
    host, separator, port_text = text.rpartition(":")
    if not separator:
        host, port_text = text, str(DEFAULT_PORT)
    allowed = _HOST_NAME
    if host.startswith("[") and host.endswith("]"):
        host, allowed = host[1:-1], _IPV6_LITERAL
    if not allowed.fullmatch(host):
        if allowed is _HOST_NAME and ":" in host:
            raise ValueError(
                f"server: expected HOST[:PORT] with an IPv6 address in brackets "
                f"([::1]:{DEFAULT_PORT}), got {spec!r}"
            )
        raise ValueError(f"server: expected HOST[:PORT], got {spec!r}")
    try:
        port = int(port_text)
    except ValueError:
        raise ValueError(f"server: expected an integer PORT in HOST[:PORT], got {spec!r}") from None
    if not 1 <= port <= 65535 - CONTROL_PORT_OFFSET:
        raise ValueError(f"server: expected PORT in 1..{65535 - CONTROL_PORT_OFFSET}, got {port}")
    return ServerAddress(host=host, port=port)


def parse_scene_address(spec: str | None) -> str:
    """A viewer's scene endpoint from ``tcp://HOST:PORT``, ``ipc://``, or ``HOST[:PORT]``.

    A ``tcp://`` (or ``ipc://``, ``inproc://``) endpoint is the scene socket
    itself; ``HOST[:PORT]`` names the server's base port, and the scene is base + 1.

    Raises:
        ValueError: As ``parse_server``.
    """
    if spec is not None and spec.startswith(("ipc://", "inproc://")):
        return spec
    if spec is not None and spec.strip().startswith("tcp://"):
        text = spec.strip()
        host, separator, _ = text.removeprefix("tcp://").rpartition(":")
        if separator and host:
            address = parse_server(text)  # validates host and port
            return tcp_endpoint(address.host, address.port)
    return parse_server(spec).scene


@dataclass(frozen=True)
class ServerKeys:
    """A server's CURVE pair (z85) and the keys it accepts, each with its name.

    Attributes:
        public: The server's public key, z85.
        secret: The server's secret key, z85.
        operators: Operator public key (z85) -> the user name it speaks for.
        viewers: Viewer public key (z85) -> its name.
    """

    public: bytes
    secret: bytes
    operators: dict[bytes, str]
    viewers: dict[bytes, str]

    @property
    def authorized(self) -> frozenset[bytes]:
        """The operators' public keys."""
        return frozenset(self.operators)


@dataclass(frozen=True)
class ClientKeys:
    """A client's (or viewer's) CURVE pair and the server's public key (z85)."""

    server_public: bytes
    public: bytes
    secret: bytes


def _check_names(kind: str, names: tuple[str, ...]) -> None:
    for name in names:
        if not name or "/" in name or name.startswith(".") or name == "server":
            raise ValueError(f"{kind}: expected plain names other than 'server', got {name!r}")


def make_keys(
    directory: Path,
    clients: tuple[str, ...] = ("client",),
    viewers: tuple[str, ...] = (DEFAULT_VIEWER_KEY,),
) -> list[Path]:
    """Create a server pair, operator and viewer pairs, and their allow-lists.

    Existing files are kept (the server pair is never overwritten, so clients
    already given ``server.key`` keep working); missing ones are created.

    Args:
        directory: Folder to fill (created when missing).
        clients: Operators: each ``NAME`` makes ``NAME.key`` / ``NAME.key_secret``,
            a key that speaks for the user ``NAME`` only, in ``authorized/``.
        viewers: Viewers and probes: each ``NAME`` pair, in ``authorized-viewers/``.

    Returns:
        The files created.

    Raises:
        ValueError: no operator, a name that is not a plain file name, the
            name ``server``, or a name given as both operator and viewer.
    """
    if not clients:
        raise ValueError("clients: expected at least one client name, got none")
    _check_names("clients", clients)
    _check_names("viewers", viewers)
    both = sorted(set(clients) & set(viewers))
    if both:
        raise ValueError(f"viewers: {both[0]!r} is already an operator's key")
    directory.mkdir(parents=True, exist_ok=True)
    folders = {AUTHORIZED_DIR: clients, AUTHORIZED_VIEWERS_DIR: viewers}
    created: list[Path] = []
    for folder in folders:
        (directory / folder).mkdir(exist_ok=True)
    for name in ("server", *clients, *viewers):
        public = directory / f"{name}.key"
        secret = directory / f"{name}.key_secret"
        if not secret.exists():
            public_path, secret_path = zmq.auth.create_certificates(str(directory), name)
            Path(secret_path).chmod(0o600)  # the secret half is for its owner only
            created += [Path(public_path), Path(secret_path)]
        for folder, names in folders.items():
            allowed = directory / folder / f"{name}.key"
            if name in names and not allowed.exists():
                shutil.copyfile(public, allowed)
                created.append(allowed)
    return created


def _named_keys(folder: Path) -> dict[bytes, str]:
    """Public key (z85) -> name (the file's stem) of every ``*.key`` in ``folder``."""
    keys: dict[bytes, str] = {}
    for path in sorted(folder.glob("*.key")):
        public, _ = _read_pair(path)
        if public in keys:
            raise ValueError(
                f"curve: {path} holds the same key as {folder / (keys[public] + '.key')}: "
                "one key speaks for one name"
            )
        keys[public] = path.stem
    return keys


def _read_pair(path: Path) -> tuple[bytes, bytes]:
    if not path.is_file():
        raise ValueError(f"curve: expected the key file {path}, which does not exist")
    try:
        public, secret = zmq.auth.load_certificate(str(path))
    except (OSError, ValueError) as error:
        raise ValueError(f"curve: cannot read a CURVE key from {path}: {error}") from None
    if public is None:
        raise ValueError(f"curve: no public key in {path}")
    return public, secret or b""


def load_server_keys(directory: Path) -> ServerKeys:
    """The server pair and the named allow-lists of ``directory`` (``footfall keys`` layout).

    Raises:
        ValueError: When ``server.key_secret`` is missing or unreadable,
            ``authorized/`` or ``authorized-viewers/`` is missing, or one key
            is in a folder twice under two names.
    """
    public, secret = _read_pair(directory / SERVER_SECRET_KEY)
    if not secret:
        raise ValueError(f"curve: {directory / SERVER_SECRET_KEY} holds no secret key")
    folders = {}
    for name in (AUTHORIZED_DIR, AUTHORIZED_VIEWERS_DIR):
        folder = directory / name
        if not folder.is_dir():
            raise ValueError(
                f"curve: expected the allow-list folder {folder}, not found "
                f"(footfall keys {directory} makes it and keeps the existing keys)"
            )
        folders[name] = _named_keys(folder)
    return ServerKeys(
        public=public,
        secret=secret,
        operators=folders[AUTHORIZED_DIR],
        viewers=folders[AUTHORIZED_VIEWERS_DIR],
    )


def load_client_keys(
    directory: Path, name: str = "client", *, ephemeral: bool = False
) -> ClientKeys:
    """The server's public key and a client (or viewer) pair from ``directory``.

    Args:
        directory: Folder holding ``server.key`` and ``NAME.key_secret``.
        name: Pair name: an operator's (``footfall keys --client NAME``) or a
            viewer's (``--viewer NAME``).
        ephemeral: When the pair is missing, make a throwaway one (a server
            refuses it; for tests of exactly that).

    Raises:
        ValueError: When ``server.key`` is missing, or the pair is missing and
            ``ephemeral`` is false.
    """
    server_public, _ = _read_pair(directory / SERVER_PUBLIC_KEY)
    secret_path = directory / f"{name}.key_secret"
    if secret_path.is_file():
        public, secret = _read_pair(secret_path)
        if secret:
            return ClientKeys(server_public=server_public, public=public, secret=secret)
    if not ephemeral:
        raise ValueError(
            f"curve: expected the key {secret_path}, which does not exist (footfall keys "
            f"{directory} --client {name} for an operator, --viewer {name} for a viewer)"
        )
    public, secret = zmq.curve_keypair()
    return ClientKeys(server_public=server_public, public=public, secret=secret)


def apply_client_curve(socket: zmq.Socket, keys: ClientKeys) -> None:
    """Make ``socket`` a CURVE client of the server (before connecting)."""
    socket.curve_serverkey = keys.server_public
    socket.curve_publickey = keys.public
    socket.curve_secretkey = keys.secret


def apply_server_curve(socket: zmq.Socket, keys: ServerKeys, domain: str) -> None:
    """Make ``socket`` a CURVE server in ZAP ``domain`` (before binding)."""
    socket.zap_domain = domain.encode()
    socket.curve_secretkey = keys.secret
    socket.curve_publickey = keys.public
    socket.curve_server = True


class AllowList:
    """ZAP credentials provider: operators on the clients domain, viewers on the viewers'.

    Counts what it refuses (``refused_clients``, ``refused_viewers``, read by
    the server's probe reply) and logs each refused key once.
    """

    def __init__(self, keys: ServerKeys) -> None:
        self.operators = frozenset(keys.operators)
        self.viewers = frozenset(keys.viewers)
        self.refused: set[bytes] = set()
        self.refused_clients = 0
        self.refused_viewers = 0

    def callback(self, domain: str, key: bytes) -> bool:
        """Whether the public ``key`` (z85) may connect to a socket of ZAP ``domain``."""
        if domain == CLIENTS_DOMAIN and key in self.operators:
            return True
        if domain == VIEWERS_DOMAIN and key in self.viewers:
            return True
        viewer = domain == VIEWERS_DOMAIN
        if viewer:
            self.refused_viewers += 1
        else:
            self.refused_clients += 1
        if key not in self.refused and len(self.refused) < 10_000:
            self.refused.add(key)
            logger.warning(
                "CURVE: refused a %s whose public key %s is not in %s/",
                "viewer" if viewer else "client",
                key.decode(errors="replace"),
                AUTHORIZED_VIEWERS_DIR if viewer else AUTHORIZED_DIR,
            )
        return False


def start_authenticator(
    context: zmq.Context, keys: ServerKeys
) -> tuple[ThreadAuthenticator, AllowList]:
    """Start the ZAP handler of a CURVE server (stop it with ``.stop()``) and its allow-list."""
    authenticator = ThreadAuthenticator(context, log=logging.getLogger(__name__ + ".zap"))
    authenticator.start()
    provider = AllowList(keys)
    authenticator.configure_curve_callback(CLIENTS_DOMAIN, credentials_provider=provider)
    authenticator.configure_curve_callback(VIEWERS_DOMAIN, credentials_provider=provider)
    return authenticator, provider


UNAUTHENTICATED_WARNING = (
    "CURVE is OFF: traffic is unauthenticated and unencrypted; anyone who can reach "
    "these ports can publish avatars and read the scene. Use 'footfall keys DIR' and "
    "'--curve DIR' on the server, clients and viewers."
)
