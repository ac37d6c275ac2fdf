#!/usr/bin/env node
// Decode an MCAP file the way Foxglove / Lichtblick do, and report what it holds.
//
// Usage: node check_mcap.mjs FILE.mcap
//
// Opens FILE with the indexed reader of @mcap/core (fails on a file without summary/index,
// as viewers degrade on those), parses every ros2msg schema with @foxglove/rosmsg
// (parse(text, {ros2: true})), decodes every message with @foxglove/rosmsg2-serialization's
// MessageReader, and prints one JSON object on stdout:
//   {"file": ..., "profile": ..., "messages": N, "topics": {"/topic": {"type": ..., "count": N}}}
// Exit status: 0 if every schema parsed and every message decoded (less than 8 bytes left over),
// 1 on any schema or decoding problem (listed in "errors" and on stderr), 2 on bad usage or a
// file that cannot be opened as an indexed MCAP.

import { open } from "node:fs/promises";

import { McapIndexedReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";

const MAX_ERRORS = 20;

function fail(code, message) {
  process.stderr.write(`check_mcap: ${message}\n`);
  process.exit(code);
}

async function main(argv) {
  if (argv.length !== 1) {
    fail(2, "usage: node check_mcap.mjs FILE.mcap");
  }
  const file = argv[0];
  let handle;
  try {
    handle = await open(file, "r");
  } catch (err) {
    fail(2, `${file}: cannot open (${err.code ?? err.message})`);
  }
  try {
    let reader;
    try {
      reader = await McapIndexedReader.Initialize({ readable: new FileHandleReadable(handle) });
    } catch (err) {
      fail(2, `${file}: not a readable indexed MCAP file (${err.message})`);
    }
    const errors = [];
    const addError = (msg) => {
      if (errors.length < MAX_ERRORS) errors.push(msg);
    };

    // One MessageReader per schema.
    const readers = new Map();
    for (const [id, schema] of reader.schemasById) {
      if (schema.encoding !== "ros2msg") {
        addError(`schema ${id} (${schema.name}): encoding ${JSON.stringify(schema.encoding)} is not ros2msg`);
        continue;
      }
      try {
        const text = new TextDecoder().decode(schema.data);
        const defs = parse(text, { ros2: true });
        readers.set(id, new MessageReader(defs));
      } catch (err) {
        addError(`schema ${id} (${schema.name}): ${err.message}`);
      }
    }

    const topics = {};
    for (const channel of reader.channelsById.values()) {
      const schema = reader.schemasById.get(channel.schemaId);
      topics[channel.topic] = { type: schema?.name ?? "", count: 0 };
      if (channel.messageEncoding !== "cdr") {
        addError(`channel ${channel.topic}: message encoding ${JSON.stringify(channel.messageEncoding)} is not cdr`);
      }
      if (!schema) {
        addError(`channel ${channel.topic}: no schema ${channel.schemaId}`);
      }
    }

    let total = 0;
    for await (const message of reader.readMessages()) {
      const channel = reader.channelsById.get(message.channelId);
      if (!channel) {
        addError(`message at ${message.logTime}: unknown channel ${message.channelId}`);
        continue;
      }
      const msgReader = readers.get(channel.schemaId);
      if (!msgReader) {
        continue; // schema error already reported
      }
      try {
        msgReader.readMessage(message.data);
        // Fewer than 8 bytes left over is end padding (rclpy/Fast CDR size the buffer with the
        // alignment of the last sequence's element type, e.g. an empty float64[]); 8 or more
        // means the payload does not match the schema.
        const trailing = message.data.byteLength - msgReader.lastReadByteLength();
        if (msgReader.lastReadHadTrailingBytes() && trailing >= 8) {
          addError(`${channel.topic} at ${message.logTime}: ${trailing} byte(s) left after decoding`);
        } else {
          topics[channel.topic].count += 1;
          total += 1;
        }
      } catch (err) {
        addError(`${channel.topic} at ${message.logTime}: ${err.message}`);
      }
    }

    const stats = reader.statistics;
    if (stats && stats.messageCount !== BigInt(total) && errors.length === 0) {
      addError(`statistics say ${stats.messageCount} messages, decoded ${total}`);
    }
    const report = { file, profile: reader.header.profile, messages: total, topics };
    if (errors.length > 0) report.errors = errors;
    process.stdout.write(`${JSON.stringify(report)}\n`);
    for (const e of errors) process.stderr.write(`check_mcap: ${e}\n`);
    process.exitCode = errors.length > 0 ? 1 : 0;
  } finally {
    await handle.close();
  }
}

main(process.argv.slice(2)).catch((err) => fail(2, err.stack ?? String(err)));
