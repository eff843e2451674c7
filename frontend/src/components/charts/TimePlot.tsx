/**
 * A time-series chart (ECharts): several series over the trial's time axis (s) with a unit on the value
 * axis, ticks, legend, hover read-out, zoom (wheel, drag, slider), gaps shaded and the current frame as a
 * cursor. Series are typed arrays drawn with LTTB decimation (about one point per pixel of the visible
 * window), so a 30,000-frame trial draws as fast as a short one. The chart's option depends on the data only:
 * the cursor is an overlay moved from the frame store without React or ECharts redrawing anything, and only
 * the small read-out under the chart re-renders on a frame step; a click in the plot seeks to that time.
 * The title is a heading in the page (not drawn in the canvas), so that screen readers and search find it;
 * the read-out gives the unit once, after the values ("x 12.3 · y 45.6 · z 7.8 mm").
 */
import type { ECharts } from "echarts/core";
import { useCallback, useEffect, useMemo, useRef } from "react";
import { useFrame, type FrameStore } from "../frameStore";
import { EChart, type ChartOption } from "./EChart";
import { frameAt, gapSpans, timePoints, type FrameRange, type Series } from "./timeSeries";

export interface PlotLine {
  name: string;
  values: Series;
  color: string;
}

interface TimePlotProps {
  title: string;
  unit: string;
  lines: PlotLine[];
  time_s: ArrayLike<number>;
  frameRate: number;
  /** The frame the cursor and read-out show. */
  frames: FrameStore;
  gaps?: FrameRange[];
  highlighted?: boolean;
  onSeek?: (frame: number) => void;
}

export function TimePlot({ title, unit, lines, time_s, frameRate, frames, gaps, highlighted, onSeek }: TimePlotProps) {
  const chart = useRef<ECharts | null>(null);
  const cursor = useRef<HTMLDivElement>(null);
  const option = useMemo<ChartOption>(() => {
    const spans = gapSpans(gaps ?? [], time_s, frameRate);
    return {
      animation: false,
      legend: { top: 2, right: 8, itemHeight: 8, textStyle: { fontSize: 12 } },
      grid: { left: 64, right: 16, top: 32, bottom: 62 },
      tooltip: { trigger: "axis", axisPointer: { type: "line" },
                 valueFormatter: (v: unknown) => (typeof v === "number" && Number.isFinite(v) ? `${v.toFixed(1)} ${unit}` : "—") },
      xAxis: { type: "value", name: "time (s)", nameLocation: "middle", nameGap: 24, min: time_s[0] ?? 0,
               max: time_s[time_s.length - 1] ?? 1, axisLabel: { fontSize: 11, hideOverlap: true } },
      yAxis: { type: "value", name: unit, nameLocation: "middle", nameGap: 48, scale: true, axisLabel: { fontSize: 11 } },
      dataZoom: [{ type: "inside", xAxisIndex: 0, filterMode: "none" },
                 { type: "slider", xAxisIndex: 0, height: 14, bottom: 4, filterMode: "none", labelFormatter: (v: number) => `${v.toFixed(1)} s` }],
      series: lines.map((line, i) => ({
        id: line.name, name: line.name, type: "line", showSymbol: false, connectNulls: false, color: line.color,
        lineStyle: { width: 1.5 }, data: timePoints(time_s, line.values), dimensions: ["time", line.name], sampling: "lttb",
        markArea: i === 0 && spans.length > 0
          ? { silent: true, itemStyle: { color: "rgba(230, 120, 120, 0.22)" }, data: spans.map(([a, b]) => [{ xAxis: a }, { xAxis: b }]) }
          : undefined,
      })),
    };
  }, [unit, lines, time_s, frameRate, gaps]);
  const place = useCallback(() => {
    const instance = chart.current;
    const node = cursor.current;
    if (!instance || !node) return;
    const frame = frames.get();
    const t = time_s[frame] ?? frame / frameRate;
    const [x] = instance.convertToPixel({ gridIndex: 0 }, [t, 0]) as number[];
    const inside = Number.isFinite(x) && instance.containPixel({ gridIndex: 0 }, [x, 40]);
    node.style.display = inside ? "block" : "none";
    node.style.transform = `translateX(${x}px)`;
  }, [frames, time_s, frameRate]);
  useEffect(() => frames.subscribe(place), [frames, place]);
  const onChart = useCallback((instance: ECharts) => {
    chart.current = instance;
    place();
  }, [place]);
  const onClickX = useCallback((t: number) => onSeek?.(frameAt(time_s, t)), [onSeek, time_s]);
  return (
    <figure className={`plot${highlighted ? " plot-highlighted" : ""}`}>
      <h3 className="plot-title">{title}</h3>
      <div className="chart-frame">
        <EChart option={option} label={`${title} over time`} onChart={onChart} onClickX={onSeek ? onClickX : undefined} className="chart chart-time" />
        <div ref={cursor} className="chart-cursor" aria-hidden="true" />
      </div>
      <PlotReadout frames={frames} lines={lines} unit={unit} />
    </figure>
  );
}

/** "At frame k: x … · y … · z … mm", the only part of a plot that re-renders on a frame step. */
function PlotReadout({ frames, lines, unit }: { frames: FrameStore; lines: PlotLine[]; unit: string }) {
  const frame = useFrame(frames);
  const at = (values: Series) => {
    const v = values[frame];
    return v === null || v === undefined || !Number.isFinite(v) ? "—" : v.toFixed(1);
  };
  return (
    <figcaption>
      At frame {frame}: {lines.map((l, i) => (
        <span key={l.name}>{i > 0 ? " · " : ""}<span style={{ color: l.color }}>{l.name} {at(l.values)}</span></span>
      ))} {unit}
    </figcaption>
  );
}
