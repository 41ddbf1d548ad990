#!/usr/bin/env node
// Watch a live Foxglove WebSocket server with Foxglove's own client and decoders.
//
//   node check_live.js ws://127.0.0.1:8765 --topics /a,/b,... [--timeout-s 120] [--until-close]
//
// Connects (retrying until the server is up) with @foxglove/ws-protocol's FoxgloveClient
// over the `ws` package (subprotocol foxglove.sdk.v1), subscribes to every advertised channel, parses each channel's
// `ros2msg` schema with @foxglove/rosmsg and decodes every message with
// @foxglove/rosmsg2-serialization. Exits 0 as soon as every topic of --topics has been
// advertised and has at least one decoded message (with --until-close: when the server
// closes the connection after that, so every message of the run is counted), 1 on a
// decode error or at the timeout, 2 on usage. Prints one JSON line: {"url", "connections", "channels": {topic: {"type", "encoding",
// "schemaEncoding", "decoded"}}, "time_messages", "errors": [...], "missing": [...]}.
'use strict';

const { FoxgloveClient } = require('@foxglove/ws-protocol');
const { parse } = require('@foxglove/rosmsg');
const { MessageReader } = require('@foxglove/rosmsg2-serialization');
const WebSocket = require('ws');

// The foxglove-sdk server (Python package foxglove-sdk 0.30) speaks `foxglove.sdk.v1`, the
// same protocol as `foxglove.websocket.v1` under a new name; FoxgloveClient (>= 0.7.5)
// leaves the subprotocol to the WebSocket it is given.
const SUBPROTOCOL = 'foxglove.sdk.v1';

function parseArgs(argv) {
  const args = { url: null, topics: [], timeoutS: 120, untilClose: false };
  for (let i = 0; i < argv.length; i += 1) {
    if (argv[i] === '--topics') args.topics = argv[++i].split(',').filter(Boolean);
    else if (argv[i] === '--timeout-s') args.timeoutS = Number(argv[++i]);
    else if (argv[i] === '--until-close') args.untilClose = true;
    else if (args.url === null) args.url = argv[i];
    else return null;
  }
  return args.url && args.topics.length && args.timeoutS > 0 ? args : null;
}

function main() {
  const args = parseArgs(process.argv.slice(2));
  if (!args) {
    process.stderr.write('usage: node check_live.js ws://HOST:PORT --topics /a,/b [--timeout-s S] [--until-close]\n');
    process.exit(2);
  }
  const report = { url: args.url, channels: {}, connections: 0, time_messages: 0,
    unadvertised: [], errors: [], missing: [] };
  let client = null;
  let finished = false;

  const finish = (code) => {
    if (finished) return;
    finished = true;
    report.missing = args.topics.filter(
      (t) => !(t in report.channels) || report.channels[t].decoded === 0);
    process.stdout.write(JSON.stringify(report) + '\n');
    if (client) client.close();
    process.exit(code);
  };
  const complete = () => args.topics.every(
    (t) => t in report.channels && report.channels[t].decoded > 0);

  setTimeout(() => finish(1), args.timeoutS * 1000);

  // Each connection has its own client, subscriptions and handlers: an event of an
  // earlier (closed) connection never subscribes on a later one, whose channel ids the
  // server has not advertised to it yet.
  let connection = 0;
  const connect = () => {
    connection += 1;
    const mine = connection;
    const current = () => mine === connection && !finished;
    const ws = new WebSocket(args.url, [SUBPROTOCOL]);
    ws.binaryType = 'arraybuffer';
    ws.on('error', () => {});       // the client below reports; a refused connection retries
    const conn = new FoxgloveClient({ ws });
    client = conn;
    const readers = new Map();      // subscription id -> {topic, reader}, of this connection
    conn.on('open', () => { report.connections += 1; });
    conn.on('close', () => {
      if (!current()) return;
      if (args.untilClose && report.connections > 0) {
        finish(complete() && !report.errors.length ? 0 : 1);   // the server ended the run
      } else {
        setTimeout(connect, 200);                               // not up yet: retry
      }
    });
    conn.on('error', () => {});
    conn.on('time', () => { if (current()) report.time_messages += 1; });
    conn.on('unadvertise', (ids) => { if (current()) report.unadvertised.push(...ids); });
    conn.on('status', (status) => {
      if (current() && status.level >= 2) report.errors.push(`server: ${status.message}`);
    });
    conn.on('advertise', (channels) => {
      if (!current()) return;
      for (const channel of channels) {
        const entry = report.channels[channel.topic] || { decoded: 0 };
        Object.assign(entry, { type: channel.schemaName, encoding: channel.encoding,
          schemaEncoding: channel.schemaEncoding });
        report.channels[channel.topic] = entry;
        if (channel.encoding !== 'cdr' || channel.schemaEncoding !== 'ros2msg') {
          report.errors.push(`${channel.topic}: encoding ${channel.encoding} / ${channel.schemaEncoding}`);
          continue;
        }
        let reader;
        try {
          reader = new MessageReader(parse(channel.schema, { ros2: true }));
        } catch (error) {
          report.errors.push(`${channel.topic} (${channel.schemaName}): ${error.message}`);
          continue;
        }
        const id = conn.subscribe(channel.id);
        readers.set(id, { topic: channel.topic, reader });
      }
    });
    conn.on('message', ({ subscriptionId, data }) => {
      if (!current()) return;
      const sub = readers.get(subscriptionId);
      if (!sub) return;
      try {
        const message = sub.reader.readMessage(data);
        if (message === null || typeof message !== 'object') throw new Error('not an object');
        report.channels[sub.topic].decoded += 1;
      } catch (error) {
        report.errors.push(`${sub.topic}: ${error.message}`);
        finish(1);
        return;
      }
      if (!args.untilClose && complete()) finish(report.errors.length ? 1 : 0);
    });
  };
  connect();
}

main();
