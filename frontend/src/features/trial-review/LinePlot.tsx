/** A small SVG time-series plot: several series over frames, gaps shaded, the current frame marked. */
import { extent, linearScale, linePath, type FrameRange, type Series } from "./plotData";

export interface PlotLine {
  name: string;
  values: Series;
  color: string;
}

interface LinePlotProps {
  title: string;
  unit: string;
  lines: PlotLine[];
  frameCount: number;
  frame: number;
  frameRate: number;
  gaps?: FrameRange[];
  highlighted?: boolean;
  onSeek?: (frame: number) => void;
}

const W = 560;
const H = 150;
const PAD = { left: 52, right: 10, top: 22, bottom: 24 };

export function LinePlot({ title, unit, lines, frameCount, frame, frameRate, gaps = [], highlighted, onSeek }: LinePlotProps) {
  const [lo, hi] = extent(lines.map((l) => l.values));
  const x = linearScale([0, Math.max(frameCount - 1, 1)], [PAD.left, W - PAD.right]);
  const y = linearScale([lo, hi], [H - PAD.bottom, PAD.top]);
  const seek = (event: React.MouseEvent<SVGSVGElement>) => {
    if (!onSeek) return;
    const box = event.currentTarget.getBoundingClientRect();
    const px = ((event.clientX - box.left) / box.width) * W;
    const f = Math.round(((px - PAD.left) / (W - PAD.left - PAD.right)) * (frameCount - 1));
    onSeek(Math.min(Math.max(f, 0), frameCount - 1));
  };
  return (
    <figure className={`plot${highlighted ? " plot-highlighted" : ""}`}>
      <svg viewBox={`0 0 ${W} ${H}`} role="img" aria-label={`${title} over time`} onClick={seek}>
        <text x={PAD.left} y={14} className="plot-title">{title}</text>
        {gaps.map((g) => (
          <rect key={`${g.start}-${g.end}`} className="gap" x={x(g.start - 0.5)} width={Math.max(x(g.end + 0.5) - x(g.start - 0.5), 1)}
                y={PAD.top} height={H - PAD.top - PAD.bottom}><title>gap: frames {g.start}–{g.end}</title></rect>
        ))}
        <line x1={PAD.left} x2={PAD.left} y1={PAD.top} y2={H - PAD.bottom} className="axis" />
        <line x1={PAD.left} x2={W - PAD.right} y1={H - PAD.bottom} y2={H - PAD.bottom} className="axis" />
        <text x={PAD.left - 4} y={PAD.top + 8} className="tick" textAnchor="end">{hi.toFixed(0)}</text>
        <text x={PAD.left - 4} y={H - PAD.bottom} className="tick" textAnchor="end">{lo.toFixed(0)}</text>
        <text x={4} y={H / 2} className="tick">{unit}</text>
        <text x={W - PAD.right} y={H - 6} className="tick" textAnchor="end">{((frameCount - 1) / frameRate).toFixed(2)} s</text>
        <text x={PAD.left} y={H - 6} className="tick">0 s</text>
        {lines.map((l) => <path key={l.name} d={linePath(l.values, x, y)} stroke={l.color} className="series" />)}
        <line x1={x(frame)} x2={x(frame)} y1={PAD.top} y2={H - PAD.bottom} className="cursor" />
      </svg>
      <figcaption>
        {lines.map((l) => {
          const v = l.values[frame];
          return <span key={l.name} style={{ color: l.color }}>{l.name}: {v === null || v === undefined ? "—" : v.toFixed(1)} </span>;
        })}
      </figcaption>
    </figure>
  );
}
