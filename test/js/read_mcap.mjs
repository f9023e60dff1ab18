// An independent reader of our recordings: Foxglove's TypeScript MCAP reader (@mcap/core, with the
// decompressors of @mcap/support) and ROS 2 message decoder (@foxglove/rosmsg2-serialization).
// Prints, as JSON, every topic's type, encoding and message count, and the decoded contents the
// Python test compares with its own reading: the URDF text, each /tf message's child frames and
// translations, the last MarkerArray, the joint_states' stamps.
//
//   node test/js/read_mcap.mjs run.mcap
import { open } from "node:fs/promises";

import { McapIndexedReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";

const file = await open(process.argv[2], "r");
const readable = {
  size: async () => BigInt((await file.stat()).size),
  read: async (offset, length) => {
    const buffer = new Uint8Array(Number(length));
    await file.read(buffer, 0, Number(length), Number(offset));
    return buffer;
  },
};
const reader = await McapIndexedReader.Initialize({
  readable,
  decompressHandlers: await loadDecompressHandlers(),
});

const decoders = new Map();
const decoderFor = (channel) => {
  if (!decoders.has(channel.id)) {
    const schema = reader.schemasById.get(channel.schemaId);
    const text = new TextDecoder().decode(schema.data);
    decoders.set(channel.id, new MessageReader(parse(text, { ros2: true })));
  }
  return decoders.get(channel.id);
};
const stamp = (s) => s.sec + 1e-9 * s.nanosec;

const topics = {};
const out = { topics, tf: [], joint_states: [], markers: null, robot_description: null };
for await (const message of reader.readMessages()) {
  const channel = reader.channelsById.get(message.channelId);
  const schema = reader.schemasById.get(channel.schemaId);
  const entry = (topics[channel.topic] ??= {
    type: schema.name, encoding: channel.messageEncoding, schema_encoding: schema.encoding, count: 0,
  });
  entry.count += 1;
  if (!["/tf", "/tf_static", "/joint_states", "/robot_description",
        "/passive_controller/markers"].includes(channel.topic)) {
    continue;
  }
  const m = decoderFor(channel).readMessage(message.data);
  if (channel.topic === "/robot_description") {
    out.robot_description = m.data;
  } else if (channel.topic === "/joint_states") {
    out.joint_states.push(stamp(m.header.stamp));
  } else if (channel.topic === "/passive_controller/markers") {
    out.markers = m.markers.map((k) => ({
      id: k.id, type: k.type, frame: k.header.frame_id,
      points: k.points.map((p) => [p.x, p.y, p.z]),
    }));
  } else {
    out.tf.push({
      static: channel.topic === "/tf_static",
      transforms: m.transforms.map((t) => ({
        parent: t.header.frame_id, child: t.child_frame_id, stamp: stamp(t.header.stamp),
        translation: [t.transform.translation.x, t.transform.translation.y,
                      t.transform.translation.z],
      })),
    });
  }
}
await file.close();
process.stdout.write(JSON.stringify(out));
