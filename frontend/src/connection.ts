// Telemetry websocket with automatic reconnection (exponential backoff with jitter) and link
// statistics: frame age, frame rate, frames lost (sequence gaps) and the server's drop count.

import { DecodeError, Frame, Hello, parseHello, SessionState, TelemetryDecoder } from './telemetry';

export type LinkState = 'connecting' | 'open' | 'reconnecting' | 'closed';

export interface LinkStats {
  state: LinkState;
  attempt: number;
  /** ms until the next reconnection attempt (when reconnecting). */
  retryInMs: number;
  frames: number;
  /** frames missing from the sequence as seen by this client. */
  gaps: number;
  /** the server's count of frames it dropped for this or all clients (health.dropped_frames). */
  serverDropped: number;
  rateHz: number;
  lastFrameAt: number;
  /** receipt time − the frame's wall_time (ms; same-clock assumption) */
  latencyMs: number;
  decodeErrors: number;
  lastError: string;
}

export interface ConnectionEvents {
  onHello?(hello: Hello, decoder: TelemetryDecoder): void;
  onFrame?(frame: Frame): void;
  onState?(state: SessionState): void;
  onLinkChange?(stats: LinkStats): void;
  /** `{"type": "error", "message": ...}` from the server (bad rate/encoding, unreadable message) */
  onServerError?(message: string): void;
  /** `{"type": "authority", ...}`: who holds control, the failsafe (docs/api.md) */
  onAuthority?(msg: Record<string, unknown>): void;
  /** `{"type": "status", "physics": ok|down|stalled, ...}`: the physics process's supervisor */
  onStatus?(msg: { physics: string; reason: string | null; restarts: number }): void;
  /** recording stopped by itself (a full disk) or cannot start (the folder cannot be written) */
  onRecording?(msg: { enabled: boolean; error: string | null }): void;
}

export interface BackoffOptions {
  initialMs: number;
  maxMs: number;
  factor: number;
  jitter: number;
}
export const DEFAULT_BACKOFF: BackoffOptions = { initialMs: 500, maxMs: 10_000, factor: 2, jitter: 0.2 };

/** Delay before reconnection attempt n (1-based), without jitter when rand() returns 0.5. */
export function backoffDelay(attempt: number, o: BackoffOptions = DEFAULT_BACKOFF, rand = Math.random): number {
  const base = Math.min(o.maxMs, o.initialMs * Math.pow(o.factor, Math.max(0, attempt - 1)));
  return Math.round(base * (1 + o.jitter * (2 * rand() - 1)));
}

type WsCtor = new (url: string) => WebSocket;

export function telemetryUrl(loc: { protocol: string; host: string }, encoding: 'json' | 'binary', rate?: number, token?: string): string {
  const proto = loc.protocol === 'https:' ? 'wss:' : 'ws:';
  const q = new URLSearchParams({ encoding });
  if (rate) q.set('rate', String(rate));
  if (token) q.set('token', token);
  return `${proto}//${loc.host}/ws/telemetry?${q}`;
}

export class TelemetryConnection {
  readonly stats: LinkStats = {
    state: 'closed',
    attempt: 0,
    retryInMs: 0,
    frames: 0,
    gaps: 0,
    serverDropped: 0,
    rateHz: 0,
    lastFrameAt: 0,
    latencyMs: NaN,
    decodeErrors: 0,
    lastError: '',
  };
  decoder: TelemetryDecoder | null = null;
  hello: Hello | null = null;
  private ws: WebSocket | null = null;
  private timer: ReturnType<typeof setTimeout> | null = null;
  private stopped = true;
  private lastSeq = -1;
  // frame timestamps for the rate estimate (fixed-size ring)
  private stamps = new Float64Array(128);
  private stampHead = 0;
  private stampCount = 0;
  private pendingState: SessionState | null = null;

  constructor(
    private readonly url: () => string,
    private readonly events: ConnectionEvents,
    private readonly Ws: WsCtor = WebSocket,
    private readonly backoff: BackoffOptions = DEFAULT_BACKOFF,
    private readonly now: () => number = () => performance.now(),
    private readonly wallNow: () => number = () => Date.now(),
  ) {}

  start(): void {
    this.stopped = false;
    this.connect();
  }

  stop(): void {
    this.stopped = true;
    if (this.timer) clearTimeout(this.timer);
    this.timer = null;
    const ws = this.ws;
    this.ws = null;
    if (ws) ws.close();
    this.setState('closed');
  }

  /** Drop the socket as if the link failed (tests, "reconnect now"). */
  kick(): void {
    this.ws?.close();
  }

  send(msg: unknown): void {
    if (this.ws && this.ws.readyState === 1) this.ws.send(JSON.stringify(msg));
  }

  /** Seed labels and modes (GET /api/state) for binary frames. */
  setSessionState(state: SessionState): void {
    this.pendingState = state;
    this.decoder?.setState(state);
  }

  private setState(s: LinkState): void {
    this.stats.state = s;
    this.events.onLinkChange?.(this.stats);
  }

  private connect(): void {
    if (this.stopped) return;
    this.timer = null;
    this.setState(this.stats.attempt > 0 ? 'reconnecting' : 'connecting');
    let ws: WebSocket;
    try {
      ws = new this.Ws(this.url());
    } catch (e) {
      this.stats.lastError = String(e);
      this.scheduleReconnect();
      return;
    }
    ws.binaryType = 'arraybuffer';
    this.ws = ws;
    ws.onmessage = (ev: MessageEvent) => this.onMessage(ev.data);
    ws.onclose = () => {
      if (this.ws !== ws) return;
      this.ws = null;
      this.decoder = null;
      this.scheduleReconnect();
    };
    ws.onerror = () => {
      this.stats.lastError = 'websocket error';
    };
  }

  private scheduleReconnect(): void {
    if (this.stopped) return;
    this.stats.attempt++;
    const delay = backoffDelay(this.stats.attempt, this.backoff);
    this.stats.retryInMs = delay;
    this.stats.rateHz = 0;
    this.setState('reconnecting');
    this.timer = setTimeout(() => this.connect(), delay);
  }

  private onMessage(data: unknown): void {
    try {
      if (typeof data === 'string') {
        const msg = JSON.parse(data) as { type?: string };
        if (msg.type === 'hello') {
          this.hello = parseHello(msg);
          this.decoder = new TelemetryDecoder(this.hello);
          if (this.pendingState) this.decoder.setState(this.pendingState);
          this.lastSeq = -1;
          this.stats.attempt = 0;
          this.stats.retryInMs = 0;
          this.setState('open');
          this.events.onHello?.(this.hello, this.decoder);
        } else if (msg.type === 'telemetry') {
          if (!this.decoder) throw new DecodeError('telemetry before hello');
          this.frame(this.decoder.decodeJson(msg));
        } else if (msg.type === 'error') {
          const text = String((msg as { message?: unknown }).message ?? 'telemetry error');
          this.stats.lastError = text;
          this.events.onServerError?.(text);
        } else if (msg.type === 'authority') {
          this.events.onAuthority?.(msg as Record<string, unknown>);
        } else if (msg.type === 'status') {
          this.events.onStatus?.(msg as unknown as { physics: string; reason: string | null; restarts: number });
        } else if (msg.type === 'recording') {
          this.events.onRecording?.(msg as unknown as { enabled: boolean; error: string | null });
        } else if (msg.type === 'state') {
          const st = msg as unknown as SessionState;
          this.pendingState = st;
          this.decoder?.setState(st);
          this.events.onState?.(st);
        }
      } else if (data instanceof ArrayBuffer) {
        if (!this.decoder) throw new DecodeError('binary frame before hello');
        this.frame(this.decoder.decodeBinary(data));
      }
    } catch (e) {
      this.stats.decodeErrors++;
      this.stats.lastError = (e as Error).message;
    }
  }

  private frame(f: Frame): void {
    const s = this.stats;
    if (this.lastSeq >= 0 && f.seq > this.lastSeq + 1) s.gaps += f.seq - this.lastSeq - 1;
    this.lastSeq = f.seq;
    s.frames++;
    if (f.health?.dropped_frames !== undefined) s.serverDropped = f.health.dropped_frames;
    const t = this.now();
    s.lastFrameAt = t;
    if (Number.isFinite(f.wall_time)) s.latencyMs = this.wallNow() - f.wall_time * 1000;
    this.stamps[this.stampHead] = t;
    this.stampHead = (this.stampHead + 1) % this.stamps.length;
    if (this.stampCount < this.stamps.length) this.stampCount++;
    this.events.onFrame?.(f);
  }

  /** Frames received in the last second (fixed-size stamp ring, up to 128 Hz). */
  measureRate(): number {
    const t = this.now();
    let n = 0;
    for (let i = 0; i < this.stampCount; i++) {
      const st = this.stamps[(this.stampHead - 1 - i + this.stamps.length) % this.stamps.length];
      if (t - st > 1000) break;
      n++;
    }
    this.stats.rateHz = n;
    return n;
  }
}
