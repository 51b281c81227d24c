"""Regenerate the Python code of the ``footfall.v1`` protobuf package.

Run from anywhere with ``python -m footfall.proto.generate`` (needs grpcio-tools, in the
``test`` extra). The generated ``footfall_pb2.py`` / ``.pyi`` are committed;
``tests/test_proto.py`` checks that regenerating changes nothing.

The ``.proto`` lives at ``proto/footfall/v1/footfall.proto`` and is compiled
with ``-I proto``, so its protobuf name is ``footfall/v1/footfall.proto`` and
the Python module is ``footfall.proto.footfall.v1.footfall_pb2``. It is one file with
no imports, so the generated code never imports a top-level ``footfall``
module (which is the CLI package).
"""

from __future__ import annotations

import sys
from pathlib import Path

PROTO_ROOT = Path(__file__).resolve().parent
"""The ``proto/`` folder: the protoc include path and the output folder."""

PROTO_FILES: tuple[str, ...] = ("footfall/v1/footfall.proto",)
"""Proto files relative to ``PROTO_ROOT``."""


def generate(output_dir: Path = PROTO_ROOT) -> list[Path]:
    """Compile ``PROTO_FILES`` into ``output_dir``.

    Args:
        output_dir: Folder that receives ``footfall/v1/footfall_pb2.py`` and
            ``.pyi`` (it must exist).

    Returns:
        The generated files.

    Raises:
        RuntimeError: When protoc reports an error.
    """
    from grpc_tools import protoc  # imported here: only needed to regenerate

    arguments = [
        "grpc_tools.protoc",
        f"-I{PROTO_ROOT}",
        f"--python_out={output_dir}",
        f"--pyi_out={output_dir}",
        *(str(PROTO_ROOT / name) for name in PROTO_FILES),
    ]
    status = protoc.main(arguments)
    if status != 0:
        raise RuntimeError(f"protoc failed with status {status}: {' '.join(arguments)}")
    generated = []
    for name in PROTO_FILES:
        stem = name.removesuffix(".proto")
        generated += [output_dir / f"{stem}_pb2.py", output_dir / f"{stem}_pb2.pyi"]
    return generated


def main() -> int:
    """Regenerate in place and list the files written."""
    for path in generate():
        print(path)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
