// The independent judge of lightstream's recordings: reads an MCAP file with the official
// TypeScript reader (@mcap/core, @mcap/nodejs; zstd through @mcap/support) and prints what it
// found as JSON: schemas, channels, message counts, and every message's log/publish time and
// payload hash (FNV-1a, 32 bit), so a test can compare it with lightstream's own reader. Every
// payload is also decoded with protobufjs from the schema the file embeds (its
// FileDescriptorSet): decode errors are counted and the `sequence` field is printed.
//
//   node read_mcap.mjs FILE [--stream]
// Indexed reading (the summary) when the file has one, else (or with --stream) the streaming
// reader, which also reads a file whose summary is missing (a killed recorder).
import { open, readFile } from "node:fs/promises";

import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import { loadDecompressHandlers } from "@mcap/support";
import protobuf from "protobufjs";
import descriptor from "protobufjs/ext/descriptor/index.js";

function fnv1a(bytes) {
  let h = 0x811c9dc5;
  for (let i = 0; i < bytes.length; i++) {
    h ^= bytes[i];
    h = Math.imul(h, 0x01000193) >>> 0;
  }
  return h >>> 0;
}

async function main() {
  const args = process.argv.slice(2);
  const file = args.find((a) => !a.startsWith("--"));
  if (!file) {
    console.error("usage: node read_mcap.mjs FILE [--stream]");
    process.exit(2);
  }
  const decompressHandlers = await loadDecompressHandlers();
  const schemas = new Map();
  const channels = new Map();
  const messages = [];
  let mode = "indexed";
  const onMessage = (m) => {
    messages.push({
      channel: m.channelId,
      sequence: m.sequence,
      log_time: m.logTime.toString(),
      publish_time: m.publishTime.toString(),
      bytes: m.data.byteLength,
      hash: fnv1a(m.data),
      data: m.data,
    });
  };

  let indexed;
  if (!args.includes("--stream")) {
    const handle = await open(file, "r");
    try {
      indexed = await McapIndexedReader.Initialize({
        readable: new FileHandleReadable(handle),
        decompressHandlers,
      });
      for (const [id, s] of indexed.schemasById) schemas.set(id, s);
      for (const [id, c] of indexed.channelsById) channels.set(id, c);
      for await (const m of indexed.readMessages()) onMessage(m);
    } catch (e) {
      indexed = undefined;  // no summary: read it as a stream below
      messages.length = 0;
      if (!String(e).includes("summary") && !String(e).includes("Footer") &&
          !String(e).includes("magic")) {
        console.error(`indexed reader: ${e}`);
      }
    } finally {
      await handle.close();
    }
  }
  if (!indexed) {
    mode = "stream";
    const reader = new McapStreamReader({ decompressHandlers, validateCrcs: true });
    reader.append(await readFile(file));
    for (let r; (r = reader.nextRecord()); ) {
      if (r.type === "Schema") schemas.set(r.id, r);
      else if (r.type === "Channel") channels.set(r.id, r);
      else if (r.type === "Message") onMessage(r);
    }
  }

  // Decoders from the embedded schemas (one protobufjs Root per schema record).
  const types = new Map();
  let decodeErrors = 0;
  for (const [id, s] of schemas) {
    try {
      const root = protobuf.Root.fromDescriptor(descriptor.FileDescriptorSet.decode(s.data));
      types.set(id, root.lookupType(s.name));
    } catch (e) {
      console.error(`schema ${s.name}: ${e}`);
      decodeErrors++;
    }
  }
  const counts = {};
  for (const m of messages) {
    const ch = channels.get(m.channel);
    const topic = ch?.topic ?? `#${m.channel}`;
    counts[topic] = (counts[topic] ?? 0) + 1;
    m.topic = topic;
    const type = ch ? types.get(ch.schemaId) : undefined;
    m.decoded_sequence = null;
    if (!type) {
      decodeErrors++;
    } else {
      try {
        const msg = type.decode(m.data);
        if (type.fields.sequence) m.decoded_sequence = String(msg.sequence ?? 0);
      } catch (e) {
        decodeErrors++;
      }
    }
    delete m.data;
  }
  const out = {
    mode,
    schemas: [...schemas.values()].map((s) => ({
      id: s.id, name: s.name, encoding: s.encoding, bytes: s.data.byteLength, hash: fnv1a(s.data),
    })),
    channels: [...channels.values()].map((c) => ({
      id: c.id, topic: c.topic, schema_id: c.schemaId, message_encoding: c.messageEncoding,
    })),
    message_count: messages.length,
    decode_errors: decodeErrors,
    counts,
    statistics: indexed?.statistics
      ? { message_count: indexed.statistics.messageCount.toString(),
          chunk_count: indexed.statistics.chunkCount }
      : null,
    messages,
  };
  process.stdout.write(JSON.stringify(out) + "\n");
}

main().catch((e) => {
  console.error(`read_mcap.mjs: ${e?.message ?? e}`);
  process.exit(1);
});
