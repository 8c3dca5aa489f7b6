"""
``asrc_recover BAG``: rebuild a readable bag after its recorder was killed (SIGKILL).

A killed recorder leaves an ``.mcap`` without its summary and no ``metadata.yaml``. The mcap
library's non-seeking reader, in file order (``log_time_order=False``), still reads every
message of every complete chunk; this command copies them into a new bag with rosbags
(``BAG.recovered`` by default), with their schemas and topics, and says how many it kept.
"""

from __future__ import annotations

import argparse
import shutil
import struct
import sys
from pathlib import Path
from typing import Sequence

from ..core.params.errors import AsrcError
from .common import fail

__all__ = ['main', 'recover']


MCAP_MAGIC = b'\x89MCAP0\r\n'


class RecoverError(AsrcError):
    """The input is not a recoverable bag."""


def recover(bag: Path, out: Path) -> dict[str, int]:
    """Copy every message readable in ``bag``'s ``.mcap`` into a new bag ``out``."""
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    files = sorted(bag.glob('*.mcap')) if bag.is_dir() else [bag]
    if not files or not files[0].is_file():
        raise RecoverError(f'{bag}: no .mcap file to recover')
    for file in files:
        with file.open('rb') as fh:
            head = fh.read(8)
        if len(head) < 8 and MCAP_MAGIC.startswith(head):
            # the writer's buffered header never reached the disk
            raise RecoverError(f'{file}: {len(head)} bytes, killed before its first chunk '
                               'was written: no complete chunk to recover')
        if head != MCAP_MAGIC:
            raise RecoverError(f'{file}: not an MCAP file')
    if out.exists():
        raise RecoverError(f'{out}: exists already, not overwriting')
    counts: dict[str, int] = {}
    typestore = get_typestore(Stores.ROS2_JAZZY)
    writer = Writer(out, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    conns: dict[int, object] = {}
    try:
        for file in files:
            with file.open('rb') as fh:
                reader = NonSeekingReader(fh)
                try:
                    for schema, channel, message in reader.iter_messages(log_time_order=False):
                        conn = conns.get(channel.id)
                        if conn is None:
                            if schema is None or schema.name not in typestore.fielddefs:
                                continue            # only the ROS 2 Jazzy standard types
                            conn = conns[channel.id] = writer.add_connection(
                                channel.topic, schema.name, typestore=typestore,
                                serialization_format='cdr')
                            counts[channel.topic] = 0
                        writer.write(conn, message.log_time, message.data)
                        counts[channel.topic] += 1
                except (McapError, EOFError, ValueError, OSError, struct.error):
                    pass                    # a truncated last chunk: stop at the last whole one
    finally:
        writer.close()
    return counts


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``asrc_recover``."""
    ap = argparse.ArgumentParser(prog='asrc_recover', description=__doc__.splitlines()[1])
    ap.add_argument('bag', type=Path, help='bag directory (or .mcap file) of a killed recorder')
    ap.add_argument('--out', type=Path, help='new bag directory (default: BAG.recovered)')
    args = ap.parse_args(argv)
    out = args.out or args.bag.with_name(args.bag.name + '.recovered')
    try:
        counts = recover(args.bag, out)
    except RecoverError as exc:
        return fail('asrc_recover', str(exc))
    total = sum(counts.values())
    if not total:
        shutil.rmtree(out, ignore_errors=True)
        return fail('asrc_recover', f'{args.bag}: no complete chunk to recover', 1)
    print(f'{out}: {total} messages recovered on {len(counts)} topics')
    return 0


if __name__ == '__main__':
    sys.exit(main())
