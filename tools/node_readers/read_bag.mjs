// Reads one .mcap with Foxglove's McapIndexedReader (what viewers use to seek) and decodes every message with
// @foxglove/rosmsg2-serialization from the file's ros2msg schemas. Prints one JSON line:
// {"statistics": N, "messages": [[topic, log time ns, sha256 of the CDR bytes, decoded field count], ...]}.
import { open } from "node:fs/promises";
import { createHash } from "node:crypto";
import { McapIndexedReader } from "@mcap/core";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";

const handle = await open(process.argv[2], "r");
const readable = {
  size: async () => BigInt((await handle.stat()).size),
  read: async (offset, length) => {
    const buffer = new Uint8Array(Number(length));
    await handle.read(buffer, 0, Number(length), Number(offset));
    return buffer;
  },
};
const reader = await McapIndexedReader.Initialize({ readable });
const decoders = new Map();
const messages = [];
for await (const message of reader.readMessages()) {
  const channel = reader.channelsById.get(message.channelId);
  let decoder = decoders.get(channel.id);
  if (decoder === undefined) {
    const schema = reader.schemasById.get(channel.schemaId);
    decoder = new MessageReader(parse(new TextDecoder().decode(schema.data), { ros2: true }));
    decoders.set(channel.id, decoder);
  }
  const decoded = decoder.readMessage(message.data);
  if (decoded === undefined || decoded === null) throw new Error(`${channel.topic}: decoded nothing`);
  const digest = createHash("sha256").update(message.data).digest("hex");
  messages.push([channel.topic, message.logTime.toString(), digest, Object.keys(decoded).length]);
}
await handle.close();
console.log(JSON.stringify({ statistics: Number(reader.statistics?.messageCount ?? -1), messages }));
