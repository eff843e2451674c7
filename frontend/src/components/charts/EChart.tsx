/**
 * Apache ECharts in React: one chart per element, the option set when it changes, resized with its box,
 * disposed on unmount. Only the chart kinds and components the pages use are registered (tree-shaken).
 */
import { BarChart, BoxplotChart, LineChart, ScatterChart } from "echarts/charts";
import {
  DataZoomComponent, GridComponent, LegendComponent, MarkAreaComponent, MarkLineComponent, TitleComponent,
  ToolboxComponent, TooltipComponent,
} from "echarts/components";
import { init, use, type ECharts, type EChartsCoreOption } from "echarts/core";
import { CanvasRenderer } from "echarts/renderers";
import { useEffect, useRef, type CSSProperties } from "react";

use([LineChart, BoxplotChart, BarChart, ScatterChart, GridComponent, TooltipComponent, LegendComponent,
     DataZoomComponent, MarkAreaComponent, MarkLineComponent, TitleComponent, ToolboxComponent, CanvasRenderer]);

export type ChartOption = EChartsCoreOption;

interface EChartProps {
  option: ChartOption;
  /** Accessible name of the chart (its canvas is an image to assistive technology). */
  label: string;
  style?: CSSProperties;
  className?: string;
  /** Called with the chart once it exists and after each option change (e.g. to place an overlay). */
  onChart?: (chart: ECharts) => void;
  /** A click in the plot area: the x-axis value under the pointer. */
  onClickX?: (x: number) => void;
  /** A click on a data item (a box, a point): its name. */
  onItemClick?: (name: string) => void;
}

export function EChart({ option, label, style, className, onChart, onClickX, onItemClick }: EChartProps) {
  const element = useRef<HTMLDivElement>(null);
  const chart = useRef<ECharts | null>(null);
  const handlers = useRef({ onChart, onClickX, onItemClick });
  handlers.current = { onChart, onClickX, onItemClick };
  useEffect(() => {
    const node = element.current!;
    const instance = init(node, undefined, { renderer: "canvas" });
    chart.current = instance;
    const resize = new ResizeObserver(() => {
      instance.resize();
      handlers.current.onChart?.(instance);
    });
    resize.observe(node);
    instance.getZr().on("click", (event) => {
      const click = handlers.current.onClickX;
      if (!click || !instance.containPixel({ gridIndex: 0 }, [event.offsetX, event.offsetY])) return;
      const [x] = instance.convertFromPixel({ gridIndex: 0 }, [event.offsetX, event.offsetY]) as number[];
      click(x);
    });
    instance.on("click", (params) => {
      if (typeof params.name === "string" && params.name) handlers.current.onItemClick?.(params.name);
    });
    instance.on("datazoom", () => handlers.current.onChart?.(instance));
    return () => {
      resize.disconnect();
      instance.dispose();
      chart.current = null;
    };
  }, []);
  useEffect(() => {
    const instance = chart.current!;
    instance.setOption(option, { notMerge: true });
    handlers.current.onChart?.(instance);
  }, [option]);
  return <div ref={element} role="img" aria-label={label} className={className ?? "chart"} style={style} />;
}
