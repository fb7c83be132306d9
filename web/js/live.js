// The live values: one WebSocket to /ws/live ({"seq": n, "values": {key: value}}, the
// newest value of each key; shore/live/hub.py), reconnecting by itself. While the socket is
// down the page says "reconnecting" and every value counts as stale: nothing shown is live.
// The first message on each connection is the hub's newest value of every key, however old:
// its listeners are told so (`snapshot`), and none of it counts as just arrived. (The hub
// is never empty: the station publishes the `run` key as it starts.)

const RETRY_MS = [250, 500, 1000, 2000, 3000];

export class LiveFeed {
  constructor(path = "/ws/live") {
    this.path = path;
    this.values = {};
    this.connected = false;
    this.listeners = new Set();
    this.stateListeners = new Set();
    this.tries = 0;
    this.closed = false;
    this.open();
  }

  url() {
    const scheme = location.protocol === "https:" ? "wss:" : "ws:";
    return `${scheme}//${location.host}${this.path}`;
  }

  open() {
    if (this.closed) return;
    const ws = new WebSocket(this.url());
    this.ws = ws;
    let snapshot = true;
    ws.onopen = () => {
      this.tries = 0;
      this.values = {};  // the first message after (re)connecting has every key's newest value
      this.setConnected(true);
    };
    ws.onmessage = (ev) => {
      let msg;
      try { msg = JSON.parse(ev.data); } catch { return; }
      const changed = msg.values || {};
      Object.assign(this.values, changed);
      const now = performance.now();
      for (const fn of this.listeners) fn(changed, this.values, now, snapshot);
      snapshot = false;
    };
    ws.onclose = () => {
      this.setConnected(false);
      if (this.closed) return;
      const wait = RETRY_MS[Math.min(this.tries, RETRY_MS.length - 1)];
      this.tries += 1;
      this.timer = setTimeout(() => this.open(), wait);
    };
    ws.onerror = () => ws.close();
  }

  setConnected(up) {
    if (this.connected === up) return;
    this.connected = up;
    for (const fn of this.stateListeners) fn(up);
  }

  /** fn(changed, all, performanceNow, snapshot) on each message; returns the unsubscribe. */
  onValues(fn) { this.listeners.add(fn); return () => this.listeners.delete(fn); }
  onState(fn) { this.stateListeners.add(fn); return () => this.stateListeners.delete(fn); }

  close() {
    this.closed = true;
    clearTimeout(this.timer);
    if (this.ws) this.ws.close();
  }
}
