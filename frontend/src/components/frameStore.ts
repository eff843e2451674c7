/**
 * A page's current frame (the review's, the kinematics page's) in a small store outside React state, so that
 * a frame step re-renders only what shows the frame (read-outs, the slider, the video overlay) and moves the
 * charts' cursors directly, not the whole page (`useSyncExternalStore`).
 */
import { useSyncExternalStore } from "react";

export interface FrameStore {
  get(): number;
  set(frame: number): void;
  /** Calls `listener` after each change; returns the unsubscribe function. */
  subscribe(listener: () => void): () => void;
}

export function createFrameStore(initial = 0): FrameStore {
  let frame = initial;
  const listeners = new Set<() => void>();
  return {
    get: () => frame,
    set(next) {
      if (next === frame) return;
      frame = next;
      for (const listener of [...listeners]) listener();
    },
    subscribe(listener) {
      listeners.add(listener);
      return () => listeners.delete(listener);
    },
  };
}

/** The store's frame; the calling component re-renders when it changes. */
export function useFrame(store: FrameStore): number {
  return useSyncExternalStore(store.subscribe, store.get);
}
