// Reads an MCAP file written by `ground` with @mcap/core (Foxglove's TypeScript reader, from
// the npm registry: nobody here wrote it) and checks it against the run log it came from, as
// `ground replay --json` and `--csv` report that log.
//
//   node check_mcap.cjs RUN.mcap REPLAY.json RUN.csv COMPRESSION
//
// COMPRESSION: what every chunk must be, "zstd" or "none"; zstd chunks are decompressed with
// fzstd (npm, another independent implementation).
//
// Both of @mcap/core's readers: the stream reader (every record from the first byte, CRCs
// checked: chunks, data section, summary) and the indexed reader (footer, summary offsets,
// statistics, chunk and message indexes, metadata index). Prints what it checked; exits 1
// naming each failure.
"use strict";
const fs = require("fs");
const { McapStreamReader, McapIndexedReader } = require("@mcap/core");
const fzstd = require("fzstd");

const [mcapPath, replayPath, csvPath, compression] = process.argv.slice(2);
const decompressHandlers = {
  zstd: (buffer, decompressedSize) => fzstd.decompress(buffer, new Uint8Array(Number(decompressedSize))),
};
const bytes = fs.readFileSync(mcapPath);
const replay = JSON.parse(fs.readFileSync(replayPath, "utf8"));
const csvLines = fs.readFileSync(csvPath, "utf8").trim().split("\n");
const cols = csvLines[0].split(",");
const rows = csvLines.slice(1).map((l) => {
  const v = l.split(",");
  const r = {};
  cols.forEach((c, i) => (r[c] = v[i] === "nan" ? NaN : Number(v[i])));
  return r;
});

const failures = [];
let checks = 0;
function expect(cond, what) {
  ++checks;
  if (!cond) failures.push(what);
}
function near(a, b, tol, what) {
  expect(Math.abs(a - b) <= tol, `${what}: ${a} vs ${b} (tolerance ${tol})`);
}

const TOPICS = {
  "/robot/pose": "foxglove.PoseInFrame",
  "/reference/pose": "foxglove.PoseInFrame",
  "/reference/path": "foxglove.PosesInFrame",
  "/tf": "foxglove.FrameTransform",
  "/telemetry": "ground.Telemetry",
  "/reference": "ground.Reference",
  "/setpoints": "ground.Setpoints",
  "/events": "ground.Event",
  "/notes": "foxglove.Log",
  "/link": "ground.LinkStats",
  "/frames/tx": "ground.Frame",
  "/frames/rx": "ground.Frame",
  "/raw/tx": "ground.RawBytes",
  "/raw/rx": "ground.RawBytes",
};

(async () => {
  // ---- the stream reader: every record, in file order, CRCs validated ----
  const stream = new McapStreamReader({ validateCrcs: true, decompressHandlers });
  stream.append(new Uint8Array(bytes.buffer, bytes.byteOffset, bytes.byteLength));
  const kinds = {};
  const streamed = [];
  const channels = new Map();
  const schemas = new Map();
  let first = null;
  let last = null;
  for (let rec; (rec = stream.nextRecord()); ) {
    if (!first) first = rec.type;
    last = rec.type;
    kinds[rec.type] = (kinds[rec.type] || 0) + 1;
    if (rec.type === "Message") streamed.push(rec);
    if (rec.type === "Channel") channels.set(rec.id, rec);
    if (rec.type === "Schema") schemas.set(rec.id, rec);
  }
  expect(stream.done(), "the stream reader reached the end of the file");
  expect(first === "Header" && last === "Footer", `first ${first}, last ${last} record`);
  expect(kinds.DataEnd === 1, "one Data End");
  expect(kinds.Statistics === 1, "one Statistics record");
  expect(kinds.Metadata >= 1, "metadata records");

  // ---- the indexed reader: the summary section ----
  const readable = {
    size: async () => BigInt(bytes.byteLength),
    read: async (offset, size) =>
      new Uint8Array(bytes.buffer, bytes.byteOffset + Number(offset), Number(size)),
  };
  const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
  const st = reader.statistics;
  const want = compression === "none" ? "" : compression;
  expect(want === "zstd" || want === "", `COMPRESSION is zstd or none, not ${compression}`);
  for (const ci of reader.chunkIndexes) {
    expect(ci.compression === want, `chunk at ${ci.chunkStartOffset}: compression "${ci.compression}", want "${want}"`);
    expect(want === "" ? ci.compressedSize === ci.uncompressedSize : ci.compressedSize < ci.uncompressedSize,
           `chunk at ${ci.chunkStartOffset}: ${ci.compressedSize} bytes of ${ci.uncompressedSize}`);
  }
  expect(st !== undefined, "statistics in the summary");
  expect(Number(st.messageCount) === streamed.length,
         `statistics: ${st.messageCount} messages, the stream has ${streamed.length}`);
  expect(reader.chunkIndexes.length === Number(st.chunkCount) && st.chunkCount > 0,
         `${reader.chunkIndexes.length} chunk indexes for ${st.chunkCount} chunks`);
  const topics = [...reader.channelsById.values()].map((c) => c.topic).sort();
  expect(JSON.stringify(topics) === JSON.stringify(Object.keys(TOPICS).sort()),
         `the channels: ${topics.join(" ")}`);
  const byTopic = {};
  for (const [id, ch] of reader.channelsById) {
    const schema = reader.schemasById.get(ch.schemaId);
    expect(schema && schema.name === TOPICS[ch.topic], `${ch.topic}: schema ${schema && schema.name}`);
    expect(schema && schema.encoding === "jsonschema" && ch.messageEncoding === "json",
           `${ch.topic}: json with a jsonschema`);
    byTopic[ch.topic] = { id, schema: JSON.parse(new TextDecoder().decode(schema.data)), msgs: [] };
    expect(channels.has(id), `${ch.topic}: its Channel record is in the data section too`);
  }
  // Messages through the indexes, CRCs validated, in log-time order; the same as the stream's.
  let prev = -1n;
  let n = 0;
  for await (const m of reader.readMessages({ validateCrcs: true })) {
    ++n;
    expect(m.logTime >= prev, "readMessages in log-time order");
    prev = m.logTime;
    const ch = reader.channelsById.get(m.channelId);
    byTopic[ch.topic].msgs.push({ t: m.logTime, seq: m.sequence, j: JSON.parse(new TextDecoder().decode(m.data)) });
  }
  expect(n === streamed.length, `indexed ${n} messages, streamed ${streamed.length}`);
  for (const [topic, c] of Object.entries(byTopic)) {
    const counted = Number(st.channelMessageCounts.get(c.id) || 0n);
    expect(counted === c.msgs.length, `${topic}: statistics ${counted}, read ${c.msgs.length}`);
    // Every message has every property of its schema, and nothing else.
    const props = Object.keys(c.schema.properties).sort().join(",");
    for (const m of c.msgs.slice(0, 50)) {
      expect(Object.keys(m.j).sort().join(",") === props, `${topic}: fields ${Object.keys(m.j)} vs ${props}`);
    }
    const seqs = c.msgs.map((m) => m.seq).sort((a, b) => a - b);
    expect(seqs.every((s, i) => s === i + 1), `${topic}: sequence numbers 1..${seqs.length}`);
  }

  // ---- against the run log ----
  const T = (t) => byTopic[t].msgs;
  const link = replay.link;
  expect(T("/telemetry").length === replay.telemetry_frames && rows.length === replay.telemetry_frames,
         `/telemetry ${T("/telemetry").length}, log ${replay.telemetry_frames}, csv ${rows.length}`);
  for (const t of ["/robot/pose", "/tf", "/reference"])
    expect(T(t).length === replay.telemetry_frames, `${t}: one per telemetry (${T(t).length})`);
  const withRef = rows.filter((r) => r.has_ref === 1).length;
  expect(withRef > 0 && T("/reference/pose").length === withRef,
         `/reference/pose ${T("/reference/pose").length}, telemetry with a reference ${withRef}`);
  expect(T("/events").length === replay.robot.events, `/events ${T("/events").length} vs ${replay.robot.events}`);
  expect(T("/frames/tx").length === link.tx_frames, `/frames/tx ${T("/frames/tx").length} vs ${link.tx_frames}`);
  expect(T("/frames/rx").length === link.rx_frames, `/frames/rx ${T("/frames/rx").length} vs ${link.rx_frames}`);
  for (const [dir, want, records] of [["tx", link.tx_bytes, replay.integrity.tx_records],
                                       ["rx", link.rx_bytes, replay.integrity.rx_records]]) {
    const raw = T(`/raw/${dir}`);
    const total = raw.reduce((s, m) => s + Buffer.from(m.j.data, "base64").length, 0);
    expect(total === want, `/raw/${dir}: ${total} bytes decoded, the log has ${want}`);
    expect(raw.every((m) => Buffer.from(m.j.data, "base64").length === m.j.length), `/raw/${dir}: length fields`);
    expect(raw.length === records, `/raw/${dir}: ${raw.length} messages, ${records} records`);
  }
  // The first bytes sent are a HELLO frame: COBS, then header version 1 and type 0x01.
  const firstTx = Buffer.from(T("/raw/tx")[0].j.data, "base64");
  expect(T("/frames/tx")[0].j.type === "HELLO", `first frame sent: ${T("/frames/tx")[0].j.type}`);
  expect(firstTx.length > 4 && firstTx.includes(0), "the first TX bytes hold a whole frame");
  const sent = new Map();
  for (const m of T("/setpoints")) {
    expect(m.j.samples.length === m.j.count, "/setpoints: count matches the samples");
    for (const s of m.j.samples) sent.set(s.index, (sent.get(s.index) || 0) + 1);
  }
  expect(sent.size === replay.setpoint_samples, `/setpoints: ${sent.size} distinct samples, log ${replay.setpoint_samples}`);
  const resent = [...sent.values()].reduce((s, k) => s + k - 1, 0);
  expect(resent === link.retransmitted_samples, `/setpoints: ${resent} samples sent again, log ${link.retransmitted_samples}`);
  const notes = T("/notes");
  expect(notes.length === replay.notes.length, `/notes ${notes.length}, log ${replay.notes.length}`);
  notes.forEach((m, i) => expect(replay.notes[i] && m.j.message === replay.notes[i].text, `/notes[${i}] "${m.j.message}"`));
  const lastLink = T("/link").at(-1).j;
  expect(T("/link").length >= Math.floor(replay.duration_s), `/link: ${T("/link").length} messages over ${replay.duration_s} s`);
  for (const k of ["tx_bytes", "rx_bytes", "tx_frames", "rx_frames", "crc_errors", "rx_seq_gaps", "unpack_errors"])
    expect(lastLink[k] === link[k], `/link last ${k}: ${lastLink[k]} vs ${link[k]}`);
  expect(lastLink.pongs === link.rtt_samples, `/link pongs ${lastLink.pongs} vs rtt samples ${link.rtt_samples}`);
  expect(T("/reference/path").length === replay.segments, `/reference/path ${T("/reference/path").length} vs ${replay.segments} segments`);
  const path = T("/reference/path")[0].j;
  expect(path.frame_id === "world" && path.poses.length > 10, `the path has ${path.poses.length} poses`);

  // Values, telemetry by telemetry, against the CSV of the same log.
  const tel = T("/telemetry");
  const ref = T("/reference");
  const pose = T("/robot/pose");
  const names = ["IDLE", "READY", "ARMED", "RUNNING", "STOPPING", "STOPPED", "ESTOP"];
  for (let i = 0; i < Math.min(tel.length, rows.length); ++i) {
    const m = tel[i].j;
    const r = rows[i];
    const at = `telemetry ${i}`;
    near(m.t_s, r.t_s, 1e-6, `${at} t_s`);
    near(m.pose.x_m, r.x_m, 1e-6, `${at} x`);
    near(m.pose.y_m, r.y_m, 1e-6, `${at} y`);
    near(m.pose.theta_rad, r.theta_rad, 1e-6, `${at} theta`);
    near(m.volts.left_v, r.volts_left_v, 1e-4, `${at} volts left`);
    near(m.error.x_m, r.robot_err_x_m, 1e-6, `${at} err x`);
    near(m.controlled_point.x_m, r.cx_m, 1e-6, `${at} C x`);
    expect(m.state === names[r.state] && m.state_code === r.state, `${at} state ${m.state} vs ${r.state}`);
    expect(m.flags.value === r.flags && m.flags.traj_done === ((r.flags & 0x20) !== 0) &&
           m.flags.saturated === ((r.flags & 0x04) !== 0), `${at} flags`);
    expect(ref[i].j.valid === (r.has_ref === 1), `${at} reference valid`);
    if (r.has_ref === 1) {
      near(ref[i].j.x_m, r.xr_m, 1e-6, `${at} reference x`);
      near(ref[i].j.error_m, r.err_m, 1e-6, `${at} error`);
    }
    // The Foxglove pose: the same point, heading as a quaternion about z.
    near(pose[i].j.pose.position.x, r.x_m, 1e-6, `${at} PoseInFrame x`);
    near(2 * Math.atan2(pose[i].j.pose.orientation.z, pose[i].j.pose.orientation.w), r.theta_rad, 1e-6, `${at} PoseInFrame yaw`);
    expect(tel[i].t === pose[i].t && pose[i].t === ref[i].t, `${at} one log time for its messages`);
  }
  // The RMS error recomputed from /reference over the settled running part = the log's.
  const settled = ref.filter((m, i) => m.j.valid && rows[i].state === 3 && m.j.traj_time_s >= replay.settle_s);
  const rms = Math.sqrt(settled.reduce((s, m) => s + m.j.error_m ** 2, 0) / settled.length);
  near(rms, replay.tracking.rms_err_m, 1e-9, "RMS error from /reference vs the log's");

  // Metadata: the run log's header and its summary.
  const meta = {};
  for await (const m of reader.readMetadata()) meta[m.name] = m.metadata;
  expect(meta.run_header && meta.run_header.get("tool") === "ground", "run_header: tool");
  expect(meta.run_header.get("wall_clock_start") === replay.run.wall_clock_start, "run_header: wall_clock_start");
  expect(JSON.stringify(JSON.parse(meta.run_header.get("trajectory"))) === JSON.stringify(replay.run.trajectory),
         "run_header: trajectory");
  expect(meta.run_summary && meta.run_summary.get("outcome") === replay.outcome, "run_summary: outcome");
  expect(Number(meta.run_summary.get("telemetry_frames")) === replay.telemetry_frames, "run_summary: telemetry_frames");
  // Log times: the wall clock of the header, plus the record times.
  const wall = BigInt(Date.parse(replay.run.wall_clock_start)) * 1000000n;
  const t0 = tel[0].t;
  expect(t0 >= wall && t0 - wall < 60n * 1000000000n, `first telemetry at ${t0}, run start ${wall}`);
  near(Number(tel.at(-1).t - tel[0].t) / 1e9, rows.at(-1).t_s - rows[0].t_s, 2e-6, "telemetry span");

  for (const f of failures) console.log("FAIL:", f);
  console.log(`${mcapPath}: ${streamed.length} messages on ${topics.length} channels, ` +
              `${st.chunkCount} chunks; ${checks} checks, ${failures.length} failed`);
  process.exit(failures.length ? 1 : 0);
})().catch((e) => {
  console.log("FAIL:", e && e.stack ? e.stack : e);
  process.exit(1);
});
