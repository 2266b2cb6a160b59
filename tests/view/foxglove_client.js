// A Foxglove client that is not ours: npm's @foxglove/ws-protocol (FoxgloveClient) over npm's
// ws, against skid-view's Foxglove port (view_foxglove_test.py installs both at test time).
// Subscribes to /skid/status and /skid/pose, collects COUNT messages of /skid/status, then sends
// an unknown op and a subscription to an unknown channel (each must get a status message and
// leave the connection open), unsubscribes /skid/status (its messages must stop) and prints one
// JSON object with what it saw.
//
//     node foxglove_client.js ws://HOST:PORT COUNT
'use strict';
const { FoxgloveClient } = require('@foxglove/ws-protocol');
const WebSocket = require('ws');

const [url, countText] = process.argv.slice(2);
const count = Number(countText);
const seen = { serverInfo: null, channels: [], status: [], pose: [], statuses: [], errors: [],
  afterUnsubscribe: 0, poseAfterUnsubscribe: 0 };
const decoder = new TextDecoder();
let statusSub = null, poseSub = null, phase = 'collect';

const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
const timer = setTimeout(() => finish('timeout in phase ' + phase), 30000);

function finish(error) {
  if (error) seen.errors.push(error);
  clearTimeout(timer);
  process.stdout.write(JSON.stringify(seen) + '\n');
  ws.close();
  setTimeout(() => process.exit(0), 200);
}

client.on('serverInfo', (info) => { seen.serverInfo = info; });
client.on('error', (e) => seen.errors.push(String(e)));
client.on('close', () => { if (phase !== 'done') finish('closed by the server in phase ' + phase); });
client.on('status', (s) => {
  seen.statuses.push(s);
  if (phase === 'bad-op' && seen.statuses.length >= 2) {
    // Both refusals answered and the connection still open: stop /skid/status.
    phase = 'unsubscribed';
    client.unsubscribe(statusSub);
    setTimeout(() => { phase = 'done'; finish(null); }, 1000);
  }
});
client.on('advertise', (channels) => {
  seen.channels.push(...channels);
  const status = channels.find((c) => c.topic === '/skid/status');
  const pose = channels.find((c) => c.topic === '/skid/pose');
  if (status) statusSub = client.subscribe(status.id);
  if (pose) poseSub = client.subscribe(pose.id);
});
client.on('message', ({ subscriptionId, timestamp, data }) => {
  const text = decoder.decode(data);
  const msg = { timestamp_ns: timestamp.toString(), value: JSON.parse(text) };
  if (phase === 'unsubscribed') {
    if (subscriptionId === statusSub) seen.afterUnsubscribe += 1;
    if (subscriptionId === poseSub) seen.poseAfterUnsubscribe += 1;
    return;
  }
  if (subscriptionId === statusSub) seen.status.push(msg);
  else if (subscriptionId === poseSub) seen.pose.push(msg);
  if (phase === 'collect' && seen.status.length >= count) {
    phase = 'bad-op';
    ws.send(JSON.stringify({ op: 'no-such-op' }));
    ws.send(JSON.stringify({ op: 'subscribe', subscriptions: [{ id: 99, channelId: 4242 }] }));
  }
});
