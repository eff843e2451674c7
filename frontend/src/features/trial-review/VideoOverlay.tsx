/**
 * The chosen camera's video at the review's frame with the virtual markers projected on it (as the paper's
 * Fig. 16); without an uploaded video the markers are drawn on the camera's blank image frame. Points and
 * labels are sized in screen pixels (labels `LABEL_PX` high however small the video is shown), drawn in
 * image pixels.
 */
import { useEffect, useRef, useState } from "react";
import { API_BASE } from "../../api/client";
import { useFrame, type FrameStore } from "../../components/frameStore";
import { placeLabels } from "./labelLayout";
import { framePositions, type MarkerColumns } from "./markerColumns";
import { projectFrame, type CameraModel } from "./projection";

/** Height of a label's text on the screen (CSS px), and the smallest radius of a point (CSS px). */
const LABEL_PX = 14;
const MIN_RADIUS_PX = 3;

interface VideoOverlayProps {
  trialId: number;
  camera: CameraModel;
  hasVideo: boolean;
  markers: MarkerColumns;
  frames: FrameStore;
  selected: string[];
}

export function VideoOverlay({ trialId, camera, hasVideo, markers, frames, selected }: VideoOverlayProps) {
  const frame = useFrame(frames);
  const { names, frameRate } = markers;
  const video = useRef<HTMLVideoElement>(null);
  const canvas = useRef<HTMLCanvasElement>(null);
  const [width, height] = camera.size_px;
  useEffect(() => {
    const element = video.current;
    // The middle of frame k's exposure (frame 0 starts at t = 0).
    if (element && element.readyState >= 1) element.currentTime = (frame + 0.5) / frameRate;
  }, [frame, frameRate, hasVideo]);
  const points = projectFrame(camera, names, framePositions(markers, frame));
  // The canvas holds the pixels it is shown with (its box × the device pixel ratio), not the camera's
  // 1920×1200: a frame step then redraws and composites a tenth of the pixels. Drawing stays in image pixels.
  const [backing, setBacking] = useState<[number, number]>([width, height]);
  useEffect(() => {
    const node = canvas.current!;
    const observer = new ResizeObserver(() => {
      const ratio = window.devicePixelRatio || 1;
      if (node.clientWidth > 0) setBacking([Math.round(node.clientWidth * ratio), Math.round(node.clientHeight * ratio)]);
    });
    observer.observe(node);
    return () => observer.disconnect();
  }, []);
  useEffect(() => {
    const context = canvas.current?.getContext("2d");
    if (!context) return;
    context.setTransform(backing[0] / width, 0, 0, backing[1] / height, 0, 0);
    context.clearRect(0, 0, width, height);
    // Image pixels per CSS pixel of the shown video (a 1920-px frame shown 560 px wide: about 3.4).
    const imagePerCss = (width * (window.devicePixelRatio || 1)) / backing[0];
    const radius = Math.max(Math.max(width, height) / 250, MIN_RADIUS_PX * imagePerCss);
    for (const p of points) {
      const isSelected = selected.includes(p.label);
      context.beginPath();
      context.arc(p.x, p.y, isSelected ? radius * 2 : radius, 0, 2 * Math.PI);
      context.fillStyle = isSelected ? "#ff8c00" : "#1e90ff";
      context.fill();
    }
    const fontPx = LABEL_PX * imagePerCss;
    context.font = `600 ${fontPx}px sans-serif`;
    const charWidth = context.measureText("M").width * 0.8;
    const labels = placeLabels(points.filter((p) => selected.includes(p.label)),
                               { charWidth, lineHeight: fontPx * 1.25, gap: radius * 2.5, imageWidth: width, imageHeight: height });
    context.textBaseline = "middle";
    for (const box of labels) {
      if (box.leader) {
        context.beginPath();
        context.moveTo(box.x, box.y);
        context.lineTo(Math.min(Math.max(box.x, box.left), box.left + box.width), Math.min(Math.max(box.y, box.top), box.top + box.height));
        context.strokeStyle = "#ffb347";
        context.lineWidth = radius / 2;
        context.stroke();
      }
      context.fillStyle = "rgba(0, 0, 0, 0.6)";
      context.fillRect(box.left, box.top, box.width, box.height);
      context.fillStyle = "#ffcc80";
      context.fillText(box.label, box.left + 2, box.top + box.height / 2);
    }
    canvas.current!.dataset.labels = JSON.stringify(labels.map((b) => [b.left, b.top, b.width, b.height]));
  });
  return (
    <figure className="overlay" style={{ aspectRatio: `${width} / ${height}` }}>
      {hasVideo ? (
        <video ref={video} src={`${API_BASE}/trials/${trialId}/videos/${encodeURIComponent(camera.name)}`} muted preload="auto"
               onLoadedMetadata={(e) => { e.currentTarget.currentTime = (frame + 0.5) / frameRate; }} />
      ) : <div className="no-video">no video uploaded for {camera.name}: markers on the blank image</div>}
      <canvas ref={canvas} width={backing[0]} height={backing[1]} data-testid="overlay-canvas" data-points={points.length} />
      <figcaption>{camera.name}: {points.length} of {names.length} markers projected at frame {frame}</figcaption>
    </figure>
  );
}
