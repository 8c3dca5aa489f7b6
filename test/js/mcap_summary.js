// Print an MCAP file's summary as one JSON line, read by @mcap/core's McapIndexedReader (the
// library Foxglove's tools read bags with): the Statistics' message count and first and last
// log times [ns, as strings], and each channel's topic with its message count.
//
//   node test/js/mcap_summary.js BAG/BAG.mcap
'use strict';

const fs = require('fs/promises');
const { McapIndexedReader } = require('@mcap/core');

async function summary(path) {
  const fh = await fs.open(path, 'r');
  try {
    const size = BigInt((await fh.stat()).size);
    const readable = {
      size: async () => size,
      read: async (offset, length) => {
        const buf = Buffer.alloc(Number(length));
        await fh.read(buf, 0, buf.length, Number(offset));
        return new Uint8Array(buf.buffer, buf.byteOffset, buf.byteLength);
      },
    };
    // the summary section only: no chunk is decompressed, so no zstd handler is needed
    const reader = await McapIndexedReader.Initialize({ readable });
    const stats = reader.statistics;
    if (stats === undefined) {
      throw new Error(`${path}: no Statistics record in the summary`);
    }
    const channels = {};
    for (const [id, channel] of reader.channelsById) {
      channels[channel.topic] = String(stats.channelMessageCounts.get(id) ?? 0n);
    }
    return {
      messageCount: String(stats.messageCount),
      messageStartTime: String(stats.messageStartTime),
      messageEndTime: String(stats.messageEndTime),
      channels,
    };
  } finally {
    await fh.close();
  }
}

summary(process.argv[2]).then(
  (out) => console.log(JSON.stringify(out)),
  (err) => {
    console.error(`mcap_summary: error: ${err.message}`);
    process.exit(1);
  },
);
