/**
 * Labels of the selected markers on the video, placed so that no two overlap: each label tries positions
 * around its point, on rings further and further out (a leader line then joins it to its point), and takes
 * the first that overlaps no label already placed and stays inside the image. Image pixels throughout.
 */

export interface LabelRequest {
  label: string;
  x: number;
  y: number;
}

export interface PlacedLabel extends LabelRequest {
  /** Top-left corner and size of the label's box. */
  left: number;
  top: number;
  width: number;
  height: number;
  /** True when the box is away from its point (draw a leader line). */
  leader: boolean;
}

interface Box {
  left: number;
  top: number;
  width: number;
  height: number;
}

const overlaps = (a: Box, b: Box) =>
  a.left < b.left + b.width && b.left < a.left + a.width && a.top < b.top + b.height && b.top < a.top + a.height;

// Directions around the point: right-up first (reading order), then the others.
const DIRECTIONS: [number, number][] = [[1, -1], [1, 1], [-1, -1], [-1, 1], [1, 0], [-1, 0], [0, -1], [0, 1]];

/**
 * Boxes for the labels (`charWidth` × characters wide, `lineHeight` high) in an image of `imageWidth` ×
 * `imageHeight`, `gap` px from the point on the first ring. Labels placed in the order given.
 */
export function placeLabels(requests: LabelRequest[], { charWidth, lineHeight, gap, imageWidth, imageHeight }:
                              { charWidth: number; lineHeight: number; gap: number; imageWidth: number; imageHeight: number }): PlacedLabel[] {
  const placed: PlacedLabel[] = [];
  for (const request of requests) {
    const width = request.label.length * charWidth + 4;
    const height = lineHeight;
    let choice: PlacedLabel | null = null;
    let fallback: PlacedLabel | null = null;
    for (let ring = 1; ring <= 8 && !choice; ring++) {
      const reach = gap * ring + (ring - 1) * lineHeight * 0.5;
      for (const [dx, dy] of DIRECTIONS) {
        const left = dx > 0 ? request.x + reach : dx < 0 ? request.x - reach - width : request.x - width / 2;
        const top = dy > 0 ? request.y + reach : dy < 0 ? request.y - reach - height : request.y - height / 2;
        const box = { ...request, left, top, width, height, leader: ring > 1 };
        const inside = left >= 0 && top >= 0 && left + width <= imageWidth && top + height <= imageHeight;
        if (!inside) continue;
        fallback ??= box;
        if (!placed.some((other) => overlaps(box, other))) {
          choice = box;
          break;
        }
      }
    }
    const box = choice ?? fallback ?? { ...request, left: Math.min(Math.max(request.x, 0), imageWidth - width),
                                        top: Math.min(Math.max(request.y, 0), imageHeight - height), width, height, leader: false };
    placed.push(box);
  }
  return placed;
}
