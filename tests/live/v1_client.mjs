// SPDX-License-Identifier: MIT OR Apache-2.0
// The @foxglove/ws-protocol client (it offers foxglove.websocket.v1) against the live view:
// subscribes to every advertised channel, decodes every message with the advertised protobuf
// FileDescriptorSets (protobufjs), and checks the content.
//
//   node v1_client.mjs URL SECONDS synthetic   checks the synthetic frames of live_synth
//                                              (crates/uvdar-live/tests/common/synth.rs)
//   node v1_client.mjs URL SECONDS OUT.json    writes the blinkers received, by frame
//
// Prints one JSON summary line and `N passed, M failed`; exits non-zero on a failure.
import { writeFileSync } from "node:fs";
import wsProtocol from "@foxglove/ws-protocol";
import protobuf from "protobufjs";
import descriptor from "protobufjs/ext/descriptor/index.js";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;

const [url, secondsArg, mode] = process.argv.slice(2);
const seconds = Number(secondsArg ?? 5);
const BASE_NS = 1700000000000000000n;
const FRAME_NS = 16666667n;

let passed = 0;
const failures = [];
function check(ok, what) {
  if (ok) passed += 1;
  else if (failures.length < 20) failures.push(what);
  else failures.length += 0;
}

const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
const channels = new Map(); // subscription id -> { topic, type }
const counts = {};
const blinkersByFrame = {};
let serverInfo = null;
let messages = 0;
let decodeErrors = 0;

client.on("serverInfo", (info) => {
  serverInfo = info;
});
client.on("error", (e) => {
  failures.push(`client error: ${e?.message ?? e}`);
});
client.on("advertise", (list) => {
  for (const ch of list) {
    check(ch.encoding === "protobuf", `${ch.topic}: encoding ${ch.encoding}`);
    check(ch.schemaEncoding === "protobuf", `${ch.topic}: schemaEncoding ${ch.schemaEncoding}`);
    const set = descriptor.FileDescriptorSet.decode(Buffer.from(ch.schema, "base64"));
    const root = protobuf.Root.fromDescriptor(set);
    const type = root.lookupType(ch.schemaName);
    const sub = client.subscribe(ch.id);
    channels.set(sub, { topic: ch.topic, type });
    counts[ch.topic] = 0;
  }
});

function frameOf(ts) {
  return Number((ts - BASE_NS) / FRAME_NS);
}

function checkSynthetic(topic, m, n, ts) {
  const exact = (ts - BASE_NS) % FRAME_NS === 0n;
  check(exact, `${topic}: timestamp ${ts} not on the frame grid`);
  const sec = Number(m.timestamp?.seconds ?? 0);
  check(BigInt(sec) * 1000000000n + BigInt(m.timestamp?.nanos ?? 0) === ts, `${topic}: header stamp`);
  switch (topic) {
    case "/camera/image": {
      const d = m.data;
      check(m.width === 752 && m.height === 480 && m.step === 752, "image size");
      check(m.encoding === "mono8", "image encoding");
      check(d.length === 752 * 480, "image bytes");
      const le = Buffer.from(d.subarray(0, 8)).readBigUInt64LE(0);
      check(Number(le) === n, `image frame ${le} != ${n}`);
      for (const i of [8, 1000, 123457, d.length - 1]) check(d[i] === (i * 7) % 251, `pixel ${i}`);
      break;
    }
    case "/uvdar/blinkers": {
      const b = m.blinkers[0];
      const bits = Array.from({ length: 8 }, (_, k) => ((n >> k) & 1 ? "1" : "0")).join("");
      check(Number(m.frame) === n, "blinkers frame");
      check(b.x === n % 700 && b.y === 240, `blinker position ${b.x},${b.y}`);
      check(b.id === (n % 7) - 1, `blinker id ${b.id}`);
      check(b.signal === bits, `blinker signal ${b.signal} != ${bits}`);
      check(b.source === (n % 2 === 0 ? "visible" : "hough"), "blinker source");
      check(Math.abs(b.yaw - n * 0.001) < 1e-9, "blinker yaw");
      break;
    }
    case "/uvdar/detections":
      check(Number(m.frame) === n, "detections frame");
      check(m.markers[0].x === n % 700 && m.words[0].marker === true, "detections content");
      break;
    case "/uvdar/annotations":
      check(m.texts.length === 1 && m.texts[0].text === ((n % 7) - 1 >= 0 ? String((n % 7) - 1) : "?"), "annotation label");
      break;
    case "/twin/truth":
      check(m.emitters[0].x === n + 0.5 && m.emitters[0].visible === (n % 2 === 0), "truth content");
      break;
    case "/uvdar/status":
      check(n % 60 === 0 && m.state === "running" && Number(m.frames) === n, "status content");
      break;
    default:
      check(false, `unexpected topic ${topic}`);
  }
}

client.on("message", ({ subscriptionId, timestamp, data }) => {
  const ch = channels.get(subscriptionId);
  if (!ch) {
    check(false, `message for unknown subscription ${subscriptionId}`);
    return;
  }
  messages += 1;
  counts[ch.topic] += 1;
  let m;
  try {
    m = ch.type.decode(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
  } catch (e) {
    decodeErrors += 1;
    check(false, `${ch.topic}: decode failed: ${e.message}`);
    return;
  }
  if (mode === "synthetic") {
    checkSynthetic(ch.topic, m, frameOf(timestamp), timestamp);
  } else if (ch.topic === "/uvdar/blinkers") {
    blinkersByFrame[String(m.frame)] = m.blinkers.map((b) => ({
      x: b.x, y: b.y, id: b.id, signal: b.signal, source: b.source,
    }));
  }
});

setTimeout(() => {
  client.close();
  check(serverInfo !== null && Array.isArray(serverInfo.capabilities) && serverInfo.capabilities.length === 0,
    "serverInfo without capabilities");
  check(ws.protocol === "foxglove.websocket.v1", `negotiated ${ws.protocol}`);
  for (const [topic, n] of Object.entries(counts)) check(n > 0, `no message on ${topic}`);
  check(Object.keys(counts).length >= 5, `only ${Object.keys(counts).length} channels advertised`);
  check(decodeErrors === 0, "decode errors");
  if (mode && mode !== "synthetic") writeFileSync(mode, JSON.stringify(blinkersByFrame));
  console.log(JSON.stringify({ client: "node-ws-protocol", subprotocol: ws.protocol, messages, counts, failures }));
  console.log(`node-v1-client: ${passed} passed, ${failures.length} failed`);
  process.exit(failures.length === 0 ? 0 : 1);
}, seconds * 1000);
