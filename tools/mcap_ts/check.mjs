// Reads a wmm trace with the MCAP project's TypeScript reader (@mcap/core's indexed reader,
// its chunks decompressed by @mcap/support's handlers) and decodes every Protobuf channel as
// Foxglove's app does: a protobufjs Root from the channel's FileDescriptorSet
// (`protobufFromBinaryDescriptor`), the message type looked up by the schema's name. Then what a
// plot panel needs of wmm's own channels: `/wmm/state` and `/wmm/plot` on every tick, the plot's
// numbers the state's by name (the tool's coordinates and set-point, each constraint's
// indicator by the mission's names, each actuator's torque).
//
//     (cd tools/mcap_ts && npm ci) && node tools/mcap_ts/check.mjs TRACE.mcap
//
// Exits non-zero with what failed.
import { open } from "node:fs/promises";
import { McapIndexedReader } from "@mcap/core";
import { loadDecompressHandlers, protobufFromBinaryDescriptor } from "@mcap/support";

const path = process.argv[2];
if (!path) {
  console.error("usage: node check.mjs TRACE.mcap");
  process.exit(2);
}
const file = await open(path, "r");
const readable = {
  size: async () => BigInt((await file.stat()).size),
  read: async (offset, size) => {
    const buf = new Uint8Array(Number(size));
    await file.read(buf, 0, Number(size), Number(offset));
    return buf;
  },
};
const reader = await McapIndexedReader.Initialize({
  readable,
  decompressHandlers: await loadDecompressHandlers(),
});

const failures = [];
const types = new Map();
for (const [id, channel] of reader.channelsById) {
  if (channel.messageEncoding !== "protobuf") continue;
  const schema = reader.schemasById.get(channel.schemaId);
  if (!schema || schema.encoding !== "protobuf") {
    failures.push(`${channel.topic}: Protobuf messages without a Protobuf schema`);
    continue;
  }
  try {
    types.set(id, protobufFromBinaryDescriptor(schema.data).lookupType(schema.name));
  } catch (e) {
    failures.push(`${channel.topic}: schema ${schema.name} does not load: ${e.message}`);
  }
}

let constraints = [];
for await (const m of reader.readMetadata({ name: "wmm.mission" })) {
  constraints = (m.metadata.get("constraints") ?? "").split(",").filter((c) => c.length > 0);
}

// The plot's torques by actuator: wmm.Torque's fields, numbered in the actuators' order.
const plotType = [...types].find(([id]) => reader.channelsById.get(id).topic === "/wmm/plot")?.[1];
const actuators = plotType
  ? plotType.root.lookupType("wmm.Torque").fieldsArray.sort((a, b) => a.id - b.id).map((f) => f.name)
  : [];

const counts = new Map();
const states = [];
const plots = [];
for await (const message of reader.readMessages()) {
  const channel = reader.channelsById.get(message.channelId);
  const type = types.get(message.channelId);
  counts.set(channel.topic, (counts.get(channel.topic) ?? 0) + 1);
  if (!type) continue;
  let decoded;
  try {
    decoded = type.toObject(type.decode(message.data), { defaults: false, arrays: true });
  } catch (e) {
    failures.push(`${channel.topic} at ${message.logTime}: ${e.message}`);
    continue;
  }
  if (channel.topic === "/wmm/state") states.push(decoded);
  if (channel.topic === "/wmm/plot") plots.push(decoded);
}

if (states.length === 0) failures.push("no Protobuf /wmm/state messages");
if (plots.length !== states.length) {
  failures.push(`${plots.length} /wmm/plot messages for ${states.length} states`);
}
const names = ["x", "y", "z"];
const close = (a, b) => a === b || (Number.isNaN(a) && Number.isNaN(b));
for (let k = 0; k < Math.min(states.length, plots.length); k++) {
  const [s, p] = [states[k], plots[k]];
  const bad = (what) => failures.push(`tick ${k} (t = ${s.t}): ${what}`);
  if (!close(s.t, p.t) || s.state !== p.state) bad(`plot t/state ${p.t}/${p.state}`);
  for (const [i, n] of names.slice(0, Math.min(3, s.xi.length)).entries()) {
    if (!close(p.tool?.[n], s.xi[i])) bad(`plot tool.${n} ${p.tool?.[n]} is not xi[${i}] ${s.xi[i]}`);
    if (!close(p.set_point?.[n], s.xi_ref[i])) bad(`plot set_point.${n} is not xi_ref[${i}]`);
  }
  for (const [i, c] of constraints.entries()) {
    const field = c.replace(/[^A-Za-z0-9]/g, "_").replace(/^(?=[0-9]|$)/, "_");
    const got = p.constraints?.[field]?.indicator;
    if (!close(got, s.indicators[i])) bad(`constraints.${field}.indicator ${got} is not ${s.indicators[i]}`);
  }
  for (const [i, a] of actuators.entries()) {
    const got = p.torque?.[a];
    if (i < (s.torque ?? []).length && !close(got, s.torque[i])) bad(`torque.${a} ${got} is not ${s.torque[i]}`);
  }
  if (failures.length > 20) break;
}

for (const [topic, n] of [...counts].sort()) {
  const id = [...reader.channelsById].find(([, c]) => c.topic === topic)?.[0];
  console.log(`  ${topic.padEnd(20)} ${types.has(id) ? "protobuf, decoded" : "not Protobuf"}  ${n} messages`);
}
if (failures.length > 0) {
  for (const f of failures.slice(0, 20)) console.error(`error: ${f}`);
  process.exit(1);
}
const last = states[states.length - 1];
console.log(
  `ok: every Protobuf channel decoded by protobufjs from the trace's descriptors; ` +
    `${plots.length} plots match their states (tool, set-point, ${constraints.length} constraints' indicators, ` +
    `${actuators.length} actuators' torques); ` +
    `last tool [${last.xi.slice(0, 3).join(", ")}]`,
);
await file.close();
