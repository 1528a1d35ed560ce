// Preallocated ring buffers for plotting. A MirrorRing stores every sample twice (at i and
// i + capacity) in one Float64Array of 2 x capacity, so the newest n samples are always one
// contiguous subarray: uPlot gets typed-array views, nothing is copied or grown per frame.

export class MirrorRing {
  readonly capacity: number;
  readonly data: Float64Array;
  private head = 0; // next write position in [0, capacity)
  private count = 0;

  constructor(capacity: number) {
    if (!Number.isInteger(capacity) || capacity < 1) throw new RangeError(`bad capacity ${capacity}`);
    this.capacity = capacity;
    this.data = new Float64Array(2 * capacity);
  }

  get length(): number {
    return this.count;
  }

  push(v: number): void {
    const h = this.head;
    this.data[h] = v;
    this.data[h + this.capacity] = v;
    this.head = h + 1 === this.capacity ? 0 : h + 1;
    if (this.count < this.capacity) this.count++;
  }

  clear(): void {
    this.head = 0;
    this.count = 0;
  }

  /** Offset in `data` of the oldest sample; samples then run contiguously for `length`. */
  private base(): number {
    return this.head + this.capacity - this.count;
  }

  /** i-th sample, 0 = oldest; negative i counts from the newest (-1 = newest). */
  get(i: number): number {
    if (i < 0) i += this.count;
    if (i < 0 || i >= this.count) return NaN;
    return this.data[this.base() + i];
  }

  last(): number {
    return this.count ? this.data[this.base() + this.count - 1] : NaN;
  }

  /** Contiguous view of samples [start, end) (0 = oldest), clamped to what is stored. */
  view(start = 0, end = this.count): Float64Array {
    start = Math.max(0, Math.min(start, this.count));
    end = Math.max(start, Math.min(end, this.count));
    const b = this.base();
    return this.data.subarray(b + start, b + end);
  }

  /** Copy out (tests, export). */
  toArray(): number[] {
    return Array.from(this.view());
  }
}

/** First index i in the (non-decreasing) ring with ring.get(i) >= x; ring.length if none. */
export function lowerBound(ring: MirrorRing, x: number): number {
  let lo = 0;
  let hi = ring.length;
  while (lo < hi) {
    const mid = (lo + hi) >>> 1;
    if (ring.get(mid) < x) lo = mid + 1;
    else hi = mid;
  }
  return lo;
}

/**
 * Time history of selected channels for up to `maxPlants` plants on one shared time axis
 * (compare mode runs the plants in lockstep). All memory is allocated up front.
 */
export class TelemetryStore {
  readonly capacity: number;
  readonly channels: string[];
  readonly time: MirrorRing;
  /** series[plant][channel] */
  readonly series: MirrorRing[][];
  private readonly colIndex: Map<string, number>;
  private sourceIndex: Int32Array = new Int32Array(0);
  plantCount = 0;
  /** Bumps whenever the layout (plants) changes or the store is cleared. */
  generation = 0;

  constructor(channels: string[], capacity: number, maxPlants = 3) {
    this.capacity = capacity;
    this.channels = channels.slice();
    this.colIndex = new Map(this.channels.map((c, i) => [c, i]));
    this.time = new MirrorRing(capacity);
    this.series = [];
    for (let p = 0; p < maxPlants; p++) this.series.push(this.channels.map(() => new MirrorRing(capacity)));
  }

  get length(): number {
    return this.time.length;
  }

  /** Map the stored channels onto a hello's channel order (-1 = not sent). */
  bindSource(sourceChannels: string[]): void {
    const idx = new Map(sourceChannels.map((c, i) => [c, i]));
    this.sourceIndex = Int32Array.from(this.channels, (c) => idx.get(c) ?? -1);
  }

  has(channel: string): boolean {
    return this.colIndex.has(channel);
  }

  ring(plant: number, channel: string): MirrorRing {
    const i = this.colIndex.get(channel);
    if (i === undefined) throw new Error(`channel ${channel} is not stored`);
    return this.series[plant][i];
  }

  clear(): void {
    this.time.clear();
    for (const plant of this.series) for (const r of plant) r.clear();
    this.generation++;
  }

  /**
   * Append one sample: t and, per plant, the values in the bound source order. Clears first
   * when time runs backwards (reset, compare restart) or the number of plants changes.
   * Returns true when the store was cleared.
   */
  push(t: number, plants: ArrayLike<number>[]): boolean {
    let cleared = false;
    const n = Math.min(plants.length, this.series.length);
    if (n !== this.plantCount || (this.time.length && t < this.time.last())) {
      this.clear();
      this.plantCount = n;
      cleared = true;
    }
    this.time.push(t);
    const src = this.sourceIndex;
    for (let p = 0; p < n; p++) {
      const values = plants[p];
      const rings = this.series[p];
      for (let c = 0; c < rings.length; c++) {
        const j = src[c];
        rings[c].push(j >= 0 ? values[j] : NaN);
      }
    }
    return cleared;
  }

  /** Index range [i0, i1) of samples with t in [tEnd - window, tEnd]. */
  windowRange(tEnd: number, window: number): [number, number] {
    const i0 = lowerBound(this.time, tEnd - window);
    let i1 = lowerBound(this.time, tEnd);
    while (i1 < this.time.length && this.time.get(i1) <= tEnd) i1++;
    return [i0, i1];
  }
}
