// The dedicated worker that beats the pilot's lease (src/heartbeat.ts): its timer does not wait
// for the page's main thread. (Typed by hand: the DOM and WebWorker libs do not mix in one
// program.)
import { serveBeats, type BeatCommand, type BeatReport } from './heartbeat';

const scope = self as unknown as { postMessage(r: BeatReport): void; onmessage: ((ev: MessageEvent<BeatCommand>) => void) | null };
const handle = serveBeats((r) => scope.postMessage(r));
scope.onmessage = (ev) => handle(ev.data);
