// A Foxglove WebSocket client for the tests of asrc_live: @foxglove/ws-protocol's FoxgloveClient
// (subprotocol foxglove.sdk.v1), CDR decoded by @foxglove/rosmsg2-serialization with the
// channels' own ros2msg schemas. It follows a JSON plan (argv[2], or stdin) and prints one JSON
// object of what it saw:
//
//   node test/js/live_client.mjs '{"url": "ws://127.0.0.1:8765", "wait": ["/live/tracking"],
//     "count": ["/joint_states"], "seconds": 4, "parameters": true,
//     "sets": [{"name": "/asrc_controller.asrc.varpi", "value": 0.3}],
//     "events": {"topic": "/live/parameter_changes", "name": "asrc.varpi", "count": 2}}'
//
// plan keys: url; wait (topics whose channels must be advertised), timeout [s]; count (topics
// to subscribe to, their messages counted over `seconds` after `warmup` seconds, the last of
// each decoded, every message of the topics in `keep` too); parameters (get them all); sets
// (each sent with an id, its answer awaited, the status messages that came meanwhile kept);
// events (a topic's messages whose `name` field matches, awaited until `count` came);
// subscribe_parameters (names whose updates are awaited and collected; "ready" goes to stderr
// once subscribed); and for the abuse tests: garbage (seconds of random binary and text frames
// and floods of requests), stall (subscribe to every channel, then stop reading the socket for
// that many seconds).
import pkg from '@foxglove/ws-protocol';
import { MessageReader } from '@foxglove/rosmsg2-serialization';
import { parse } from '@foxglove/rosmsg';
import WebSocket from 'ws';
import { randomBytes } from 'crypto';

const { FoxgloveClient } = pkg;
const plan = JSON.parse(process.argv[2] ?? (await new Promise((resolve) => {
  let text = '';
  process.stdin.on('data', (d) => { text += d; });
  process.stdin.on('end', () => resolve(text));
})));
const timeout = (plan.timeout ?? 20) * 1000;
const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));
const out = { channels: [], counts: {}, rates: {}, last: {}, statuses: [], sets: [],
              events: [], errors: [], closed: false };

// plain JSON of a decoded message: typed arrays as arrays, bigints as numbers
function plain(value) {
  if (typeof value === 'bigint') return Number(value);
  if (ArrayBuffer.isView(value)) return Array.from(value, plain);
  if (Array.isArray(value)) return value.map(plain);
  if (value && typeof value === 'object') {
    return Object.fromEntries(Object.entries(value).map(([k, v]) => [k, plain(v)]));
  }
  if (typeof value === 'number' && !Number.isFinite(value)) return String(value);
  return value;
}

async function until(predicate, what, ms = timeout) {
  const end = Date.now() + ms;
  while (!predicate()) {
    if (Date.now() > end) throw new Error(`timed out after ${ms / 1000} s waiting for ${what}`);
    await sleep(20);
  }
}

const ws = new WebSocket(plan.url, [plan.subprotocol ?? 'foxglove.sdk.v1']);
const client = new FoxgloveClient({ ws });
const channels = new Map();          // topic -> channel
const readers = new Map();           // channel id -> MessageReader
const subscriptions = new Map();     // subscription id -> topic
const counting = new Map();          // topic -> {n, first, last}
const parameterAnswers = new Map();  // request id -> parameters
let updates = [];
let serverInfo = null;
let open = false;

client.on('open', () => { open = true; });
client.on('serverInfo', (info) => { serverInfo = info; });
client.on('error', (err) => { out.errors.push(String(err?.message ?? err)); });
client.on('close', () => { out.closed = true; });
client.on('status', (s) => { out.statuses.push({ level: s.level, message: s.message }); });
client.on('time', (t) => { out.time = Number(t.timestamp); });
client.on('advertise', (list) => {
  for (const ch of list) {
    channels.set(ch.topic, ch);
    out.channels.push({ topic: ch.topic, schemaName: ch.schemaName, encoding: ch.encoding,
                        schemaEncoding: ch.schemaEncoding });
  }
});
client.on('unadvertise', (ids) => {
  for (const [topic, ch] of channels) if (ids.includes(ch.id)) channels.delete(topic);
});
client.on('parameterValues', (ev) => {
  if (ev.id) parameterAnswers.set(ev.id, ev.parameters);
  else updates = updates.concat(ev.parameters);
});
client.on('message', (ev) => {
  const topic = subscriptions.get(ev.subscriptionId);
  const seen = counting.get(topic);
  if (!seen) return;
  seen.n += 1;
  seen.when.push(Date.now());
  seen.raw = ev.data;
  if ((plan.keep ?? []).includes(topic)) seen.kept.push(ev.data);
});

function reader(topic) {
  const ch = channels.get(topic);
  if (!readers.has(ch.id)) readers.set(ch.id, new MessageReader(parse(ch.schema, { ros2: true })));
  return readers.get(ch.id);
}

function decode(topic, data) {
  return plain(reader(topic).readMessage(new Uint8Array(data.buffer, data.byteOffset,
                                                        data.byteLength)));
}

function subscribe(topic) {
  const ch = channels.get(topic);
  if (!ch) throw new Error(`no channel ${topic}; have ${[...channels.keys()].join(' ')}`);
  const id = client.subscribe(ch.id);
  subscriptions.set(id, topic);
  counting.set(topic, { n: 0, when: [], raw: null, kept: [] });
}

async function abuse(seconds) {
  // random binary and text frames, straight on the socket, with request floods between them
  const end = Date.now() + seconds * 1000;
  let frames = 0;
  let requests = 0;
  while (Date.now() < end && ws.readyState === WebSocket.OPEN) {
    for (let k = 0; k < 50; k += 1) {
      ws.send(randomBytes(1 + Math.floor(Math.random() * 512)));
      ws.send(randomBytes(64).toString('latin1'));
      ws.send(JSON.stringify({ op: 'subscribe', subscriptions: [{ id: k, channelId: 1e9 }] }));
      ws.send('{"op": "getParameters", "parameterNames": []');       // malformed JSON
      frames += 4;
    }
    for (let k = 0; k < 20; k += 1) {
      client.getParameters([], `flood-${requests}`);
      client.setParameters([{ name: '/asrc_controller.asrc.varpi', value: 'x' }], `s${requests}`);
      client.subscribeParameterUpdates(['/no.such']);
      requests += 3;
    }
    await sleep(5);
  }
  out.abuse = { frames, requests, open: ws.readyState === WebSocket.OPEN };
}

try {
  await until(() => open && serverInfo, 'the connection and serverInfo');
  out.serverInfo = { name: serverInfo.name, capabilities: serverInfo.capabilities };
  await until(() => (plan.wait ?? []).every((t) => channels.has(t)),
              `channels ${(plan.wait ?? []).filter((t) => !channels.has(t)).join(' ')}`);
  if (plan.garbage) await abuse(plan.garbage);
  if (plan.stall) {
    for (const topic of channels.keys()) subscribe(topic);
    ws._socket.pause();                  // never read again: the server's queue fills
    await sleep(plan.stall * 1000);
    out.stalled = true;
  }
  for (const topic of plan.count ?? []) subscribe(topic);
  const ev = plan.events;
  if (ev && !counting.has(ev.topic)) subscribe(ev.topic);
  if (plan.subscribe_parameters) client.subscribeParameterUpdates(plan.subscribe_parameters);
  process.stderr.write('ready\n');      // subscribed: what happens from now on is seen
  if (ev) {
    client.on('message', (m) => {
      if (subscriptions.get(m.subscriptionId) !== ev.topic) return;
      const msg = decode(ev.topic, m.data);
      if (!ev.name || msg.name === ev.name) out.events.push(msg);
    });
  }
  if (plan.count) {
    await sleep((plan.warmup ?? 1) * 1000);
    const start = Date.now();
    for (const seen of counting.values()) { seen.when = []; }
    await sleep((plan.seconds ?? 3) * 1000);
    const span = (Date.now() - start) / 1000;
    for (const topic of plan.count) {
      const seen = counting.get(topic);
      const n = seen.when.filter((t) => t >= start).length;
      out.counts[topic] = n;
      out.rates[topic] = n / span;
      if (seen.raw) out.last[topic] = decode(topic, seen.raw);
      if (seen.kept.length) {
        out.kept = { ...out.kept, [topic]: seen.kept.map((d) => decode(topic, d)) };
      }
    }
  }
  if (plan.parameters) {
    client.getParameters([], 'all');
    await until(() => parameterAnswers.has('all'), 'the parameters');
    out.parameters = parameterAnswers.get('all');
  }
  for (const [k, set] of (plan.sets ?? []).entries()) {
    const id = `set-${k}`;
    const before = out.statuses.length;
    client.setParameters([{ name: set.name, value: set.value }], id);
    await until(() => parameterAnswers.has(id), `the answer to setting ${set.name}`);
    await sleep(500);                    // a refusal's status comes beside the answer
    out.sets.push({ name: set.name, value: set.value, answer: parameterAnswers.get(id),
                    statuses: out.statuses.slice(before) });
  }
  if (ev) {
    await until(() => out.events.length >= (ev.count ?? 1),
                `${ev.count ?? 1} message(s) on ${ev.topic} naming ${ev.name}`);
  }
  if (plan.subscribe_parameters) {
    await until(() => updates.length > 0, 'an update of the subscribed parameters');
  }
  out.updates = updates;
} catch (err) {
  out.errors.push(String(err?.message ?? err));
}
out.open = ws.readyState === WebSocket.OPEN;
client.close();
process.stdout.write(JSON.stringify(out) + '\n', () => process.exit(0));   // all of it, piped
