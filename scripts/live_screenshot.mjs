// Screenshot of ftnav's Foxglove layout on a live run, for the README (docs/img/live_layout.png).
//
// Not run by the tests or CI. Start it through scripts/live_screenshot.sh, which installs what it
// needs under /tmp (nothing of it is a dependency of ftnav) and sets NODE_PATH.
//
// What it does, all on 127.0.0.1:
//   1. `ftnav layout --out DIR/ftnav.json`, the layout the README tells users to import;
//   2. `ftnav run SCENARIO --live --port 0 --rate RATE`, and reads the ws:// URL it prints;
//   3. a relay between the viewer and that server (see below);
//   4. an HTTP server for the viewer: Foxglove Studio 1.48.0's web build, which the npm package
//      @foxglove/studio-base ships in assets/ (a UMD bundle with react / react-dom 17 as externals),
//      started by the small page below with the layout in an in-memory layout store;
//   5. headless chromium (playwright-core) opening
//      /?ds=foxglove-websocket&ds.url=ws://RELAY&layoutId=ftnav. ftnav starts the run at the first
//      subscription; the relay pauses it there at once (ftnav's playback control) until the viewer
//      has subscribed to the --wait-for topics and its subscriptions have been quiet for
//      --settle-s, so that no panel misses the run's start. Then it plays, is paused again when the
//      run's clock (the server's `time` messages) reaches --at-s, and after --settle-s more (the
//      viewer draws what it has) the PNG is taken. (Meanwhile the 3D panel's first-use tooltip is
//      dismissed and the left sidebar folded.)
//
// The relay: Foxglove Studio 1.48 (2023) opens its WebSocket with the subprotocol
// "foxglove.websocket.v1"; foxglove-sdk 0.30, which ftnav's --live uses, accepts the same protocol
// only under its new name "foxglove.sdk.v1". The relay accepts the old name from the browser,
// connects to ftnav with the new one and passes every frame through unchanged, both ways; the
// only frames of its own are the two pause requests and the play request of step 5.
//
// Usage: node scripts/live_screenshot.mjs [--out docs/img/live_layout.png] [--scenario default]
//        [--rate 1] [--at-s 11] [--width 1600] [--height 900] [--python PY] [--chromium PATH]
//        [--settle-s 4] [--wait-for /scene,/tf] [--timeout-s 180]
//        [--debug 1: log each subscription's time; also OUT.debug.png, with the 3D panel's settings open]

import { spawn, spawnSync } from "node:child_process";
import fs from "node:fs";
import http from "node:http";
import os from "node:os";
import path from "node:path";
import { createRequire } from "node:module";

const require = createRequire(path.join(process.env.NODE_PATH ?? process.cwd(), "x.js"));
const { WebSocket, WebSocketServer } = require("ws");
const { chromium } = require("playwright-core");

// -- arguments -------------------------------------------------------------------------------
const opts = {
  out: "docs/img/live_layout.png",
  scenario: "default",
  rate: "1",
  "at-s": "11",
  width: "1600",
  height: "900",
  python: process.env.FTNAV_PYTHON ?? "python",
  chromium: "/usr/bin/chromium",
  "timeout-s": "180",
  "settle-s": "4",
  "wait-for": "/scene,/tf",
  debug: "0",
};
const argv = process.argv.slice(2);
for (let i = 0; i < argv.length; i += 2) {
  const key = argv[i].replace(/^--/, "");
  if (!(key in opts) || argv[i + 1] === undefined) {
    console.error(`live_screenshot: unknown option or missing value: ${argv[i]}`);
    process.exit(2);
  }
  opts[key] = argv[i + 1];
}
const atNs = BigInt(Math.round(Number(opts["at-s"]) * 1e9));
const studioAssets = path.join(path.dirname(require.resolve("@foxglove/studio-base/package.json")), "assets");
const studioVersion = require("@foxglove/studio-base/package.json").version;
const reactUmd = path.join(path.dirname(require.resolve("react/package.json")), "umd/react.production.min.js");
const reactDomUmd = path.join(path.dirname(require.resolve("react-dom/package.json")), "umd/react-dom.production.min.js");
const work = fs.mkdtempSync(path.join(os.tmpdir(), "ftnav-livesnap-"));
const log = (...a) => console.log("live_screenshot:", ...a);

// -- 1. the layout ------------------------------------------------------------------------------
const layoutPath = path.join(work, "ftnav.json");
const lay = spawnSync(opts.python, ["-m", "ftnav.cli", "layout", "--out", layoutPath], { stdio: "inherit" });
if (lay.status !== 0) {
  console.error("live_screenshot: `ftnav layout` failed");
  process.exit(1);
}

// -- 2. the live run -------------------------------------------------------------------------------
const run = spawn(opts.python, ["-m", "ftnav.cli", "run", opts.scenario, "--live", "--port", "0", "--rate", opts.rate],
  { stdio: ["ignore", "pipe", "inherit"] });
const upstreamUrl = await new Promise((resolve, reject) => {
  let buf = "";
  run.stdout.on("data", (chunk) => {
    buf += chunk.toString();
    const m = buf.match(/live: (ws:\/\/[0-9.]+:\d+)/);
    if (m) resolve(m[1]);
  });
  run.on("exit", (code) => reject(new Error(`ftnav run exited (${code}) before serving`)));
});
run.stdout.on("data", () => {}); // keep draining
log(`ftnav serves ${upstreamUrl}`);

// -- 3. the relay -------------------------------------------------------------------------------------
const stats = { simTimeNs: 0n, messages: 0, topics: new Map(), subscribed: new Set(), lastSubscribeMs: 0, serverName: "" };
let toServer; // sends one frame to ftnav (queued until the upstream socket is open)
const relay = new WebSocketServer({
  host: "127.0.0.1",
  port: 0,
  handleProtocols: (protocols) => (protocols.has("foxglove.websocket.v1") ? "foxglove.websocket.v1" : false),
});
relay.on("connection", (down) => {
  const up = new WebSocket(upstreamUrl, ["foxglove.sdk.v1"]);
  const pending = [];
  const send = (data, binary) => (up.readyState === WebSocket.OPEN ? up.send(data, { binary }) : pending.push([data, binary]));
  toServer = send;
  up.on("open", () => {
    for (const [data, binary] of pending) up.send(data, { binary });
    pending.length = 0;
  });
  down.on("message", (data, binary) => {
    send(data, binary);
    if (!binary) {
      const msg = JSON.parse(data.toString());
      if (msg.op === "subscribe") {
        // ftnav starts the run at the first subscription: hold it there until the viewer's other
        // panels have subscribed too (see the main part below)
        if (stats.subscribed.size === 0) {
          playback(true, "hold");
          stats.firstSubscribeMs = Date.now();
        }
        const topics = msg.subscriptions.map((s) => stats.topics.get(s.channelId));
        for (const t of topics) stats.subscribed.add(t);
        stats.lastSubscribeMs = Date.now();
        if (opts.debug !== "0") log(`subscribe +${((Date.now() - stats.firstSubscribeMs) / 1000).toFixed(2)} s: ${topics.join(" ")}`);
      }
    }
  });
  up.on("message", (data, binary) => {
    if (binary) {
      if (data[0] === 0x01) stats.messages += 1; // message data
      else if (data[0] === 0x02) stats.simTimeNs = data.readBigUInt64LE(1); // time
    } else {
      const msg = JSON.parse(data.toString());
      if (msg.op === "serverInfo") stats.serverName = msg.name;
      if (msg.op === "advertise") for (const c of msg.channels) stats.topics.set(c.id, c.topic);
    }
    if (down.readyState === WebSocket.OPEN) down.send(data, { binary });
  });
  up.on("close", () => down.close());
  down.on("close", () => up.close());
  up.on("error", (e) => log("upstream error:", e.message));
});

// A playback-control request to ftnav (its --live server has the capability; Studio 1.48 predates
// it): client binary op 0x03, command u8 (0 play, 1 pause), speed f32, had_seek u8, seek time u64,
// request id (u32 length + UTF-8).
function playback(pause, requestId) {
  const rid = Buffer.from(requestId);
  const b = Buffer.alloc(19 + rid.length);
  b.writeUInt8(0x03, 0);
  b.writeUInt8(pause ? 1 : 0, 1);
  b.writeFloatLE(1.0, 2);
  b.writeUInt8(0, 6);
  b.writeBigUInt64LE(0n, 7);
  b.writeUInt32LE(rid.length, 15);
  rid.copy(b, 19);
  toServer(b, true);
}
await new Promise((r) => relay.on("listening", r));
const relayUrl = `ws://127.0.0.1:${relay.address().port}`;

// -- 4. the viewer's page ------------------------------------------------------------------------------
// The page maps the bundle's UMD externals onto window.react / window["react-dom"], loads the bundle
// (its exports land on window), and renders <App> with the Foxglove WebSocket data source, an
// in-memory app configuration and an in-memory layout store that holds ftnav's layout as "ftnav".
const bootJs = `
window.react = window.React; window["react-dom"] = window.ReactDOM;
`;
const mainJs = `
(async () => {
  const layoutData = await (await fetch("/ftnav.json")).json();
  const now = new Date().toISOString();
  const layouts = new Map([["local", new Map([["ftnav", {
    id: "ftnav", name: "ftnav", permission: "CREATOR_WRITE",
    baseline: { data: layoutData, savedAt: now }, working: undefined, syncInfo: undefined,
  }]])]]);
  const ns = (n) => { if (!layouts.has(n)) layouts.set(n, new Map()); return layouts.get(n); };
  const layoutStorage = {
    list: async (n) => [...ns(n).values()],
    get: async (n, id) => ns(n).get(id),
    put: async (n, layout) => { ns(n).set(layout.id, layout); return layout; },
    delete: async (n, id) => { ns(n).delete(id); },
    importLayouts: async () => {},
  };
  const values = new Map([["telemetry.telemetryEnabled", false], ["telemetry.crashReportingEnabled", false],
                          ["hideSignInPrompt", true], ["ui.open-dialog-startup", false]]);
  const listeners = new Map();
  const appConfiguration = {
    get: (k) => values.get(k),
    set: async (k, v) => { values.set(k, v); for (const cb of listeners.get(k) ?? []) cb(v); },
    addChangeListener: (k, cb) => { if (!listeners.has(k)) listeners.set(k, new Set()); listeners.get(k).add(cb); },
    removeChangeListener: (k, cb) => { listeners.get(k)?.delete(cb); },
  };
  await window.initI18n();
  window.ReactDOM.render(window.React.createElement(window.App, {
    deepLinks: [window.location.href],
    appConfiguration,
    dataSources: [new window.FoxgloveWebSocketDataSourceFactory()],
    layoutStorage,
    extensionLoaders: [],
    enableGlobalCss: true,
  }), document.getElementById("root"));
})();
`;
const html = `<!doctype html><html><head><meta charset="utf-8"><title>Foxglove Studio ${studioVersion}</title>
<style>html,body,#root{height:100%;margin:0}</style></head><body><div id="root"></div>
<script src="/react.js"></script><script src="/react-dom.js"></script><script src="/boot.js"></script>
<script src="/studio/index.js"></script><script src="/main.js"></script></body></html>`;
const types = { ".js": "text/javascript", ".wasm": "application/wasm", ".png": "image/png", ".ttf": "font/ttf",
  ".json": "application/json", ".html": "text/html" };
const server = http.createServer((req, res) => {
  const url = new URL(req.url, "http://x");
  const fixed = { "/": [html, ".html"], "/boot.js": [bootJs, ".js"], "/main.js": [mainJs, ".js"] };
  const files = { "/react.js": reactUmd, "/react-dom.js": reactDomUmd, "/ftnav.json": layoutPath };
  let body;
  let ext;
  if (url.pathname in fixed) [body, ext] = fixed[url.pathname];
  else if (url.pathname in files) [body, ext] = [fs.readFileSync(files[url.pathname]), path.extname(files[url.pathname])];
  else if (url.pathname.startsWith("/studio/")) {
    const file = path.join(studioAssets, path.basename(url.pathname));
    if (fs.existsSync(file)) [body, ext] = [fs.readFileSync(file), path.extname(file)];
  }
  if (body === undefined) {
    res.writeHead(404).end();
    return;
  }
  res.writeHead(200, { "content-type": types[ext] ?? "application/octet-stream" }).end(body);
});
await new Promise((r) => server.listen(0, "127.0.0.1", r));
const pageUrl = `http://127.0.0.1:${server.address().port}/?ds=foxglove-websocket&ds.url=${encodeURIComponent(relayUrl)}&layoutId=ftnav`;

// -- 5. the browser ------------------------------------------------------------------------------------
const browser = await chromium.launch({
  executablePath: opts.chromium,
  args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader"],
});
let failed = false;
try {
  const context = await browser.newContext({ viewport: { width: Number(opts.width), height: Number(opts.height) } });
  const page = await context.newPage();
  page.on("pageerror", (e) => log("page error:", e.message));
  log(`opening ${pageUrl}`);
  await page.goto(pageUrl);
  const deadline = Date.now() + Number(opts["timeout-s"]) * 1000;
  const settleMs = Number(opts["settle-s"]) * 1000;
  const until = async (what, done) => {
    while (!done()) {
      if (Date.now() > deadline) throw new Error(`timed out waiting for ${what}`);
      if (run.exitCode !== null) throw new Error(`ftnav run ended (${run.exitCode}) while waiting for ${what}`);
      await new Promise((r) => setTimeout(r, 50));
    }
  };
  // While the run is held at its first step: dismiss the 3D panel's first-use tooltip and fold the
  // left sidebar (the data source list), so that the picture is the layout alone.
  const dismiss = page.locator('[aria-label="Dismiss"]').first();
  await dismiss.waitFor({ timeout: Number(opts["timeout-s"]) * 1000 });
  await dismiss.click();
  await page.locator('[role="tab"][aria-selected="true"][data-sidebar-key]').first().click();
  // The plots subscribe first; the 3D panel (a larger chunk, WebGL) seconds later under load.
  const waitFor = opts["wait-for"].split(",").filter((t) => t);
  await until(`the viewer's subscriptions (${waitFor.join(" ")})`, () => waitFor.every((t) => stats.subscribed.has(t)) &&
    stats.subscribed.size > 0 && Date.now() - stats.lastSubscribeMs > settleMs);
  log(`the viewer subscribed to ${stats.subscribed.size} topics; playing`);
  playback(false, "play");
  await until(`sim t = ${opts["at-s"]} s`, () => stats.simTimeNs >= atNs);
  playback(true, "shot");
  await new Promise((r) => setTimeout(r, settleMs)); // the viewer draws what it has received
  if (run.exitCode !== null) throw new Error(`the run ended (at ${Number(stats.simTimeNs) / 1e9} s) before the picture: take a smaller --at-s`);
  fs.mkdirSync(path.dirname(path.resolve(opts.out)), { recursive: true });
  await page.screenshot({ path: opts.out });
  if (opts.debug !== "0") {
    // a second picture with the 3D panel's settings open: they list each topic's errors
    await page.locator('[title="Settings"]').first().click();
    await page.waitForTimeout(1500);
    await page.screenshot({ path: opts.out.replace(/\.png$/, "") + ".debug.png" });
  }
  log(`${opts.out}: Foxglove Studio ${studioVersion} (@foxglove/studio-base), chromium ${browser.version()}, ` +
    `${opts.width}x${opts.height}, scenario ${opts.scenario} at sim t = ${(Number(stats.simTimeNs) / 1e9).toFixed(2)} s, ` +
    `server "${stats.serverName}", ${stats.topics.size} channels advertised, ${stats.messages} messages relayed; ` +
    `the viewer subscribed to ${stats.subscribed.size}: ${[...stats.subscribed].sort().join(" ")}`);
} catch (e) {
  failed = true;
  console.error("live_screenshot:", e.message);
} finally {
  await browser.close();
  run.kill("SIGINT");
  await new Promise((r) => (run.exitCode !== null ? r() : run.on("exit", r)));
  relay.close();
  server.close();
  fs.rmSync(work, { recursive: true, force: true });
}
process.exit(failed ? 1 : 0);
