/**
 * One calibration: its cameras (with the file's names where they differ from the rig's), the quality
 * report's figures, the camera map, and the image coverage (the calibration's own points, or for an
 * imported file a trial's detections made with it) or a sentence saying why there is none.
 */
import { useQuery } from "@tanstack/react-query";
import { Link } from "react-router-dom";
import { API_BASE, api, unwrap } from "../../api/client";
import { queryKeys } from "../../api/queryKeys";
import { ProblemAlert } from "../../components/ProblemAlert";
import { CalibrationActions } from "./CalibrationActions";

type Figures = Record<string, unknown>;

function Figure({ name, value }: { name: string; value: unknown }) {
  if (value !== null && typeof value === "object" && !Array.isArray(value)) {
    return (
      <details open>
        <summary>{name.replaceAll("_", " ")}</summary>
        <FiguresTable figures={value as Figures} />
      </details>
    );
  }
  const text = typeof value === "number" ? (Number.isInteger(value) ? String(value) : value.toFixed(3))
    : Array.isArray(value) ? value.map((v) => (typeof v === "number" ? v.toFixed(3) : String(v))).join(", ") : String(value);
  return <div className="figure"><span>{name.replaceAll("_", " ")}</span> <strong>{text}</strong></div>;
}

function FiguresTable({ figures }: { figures: Figures }) {
  return <div className="figures">{Object.entries(figures).map(([k, v]) => <Figure key={k} name={k} value={v} />)}</div>;
}

export function CalibrationPage({ id: calibrationId }: { id: number }) {
  const path = { params: { path: { calibration_id: calibrationId } } };
  const calibration = useQuery({ queryKey: queryKeys.calibration(calibrationId), queryFn: async () => unwrap(await api.GET("/api/v1/calibrations/{calibration_id}", path)) });
  const rigId = calibration.data?.rig_id;
  const rig = useQuery({ queryKey: queryKeys.rig(rigId ?? 0), enabled: rigId !== undefined,
    queryFn: async () => unwrap(await api.GET("/api/v1/rigs/{rig_id}", { params: { path: { rig_id: rigId as number } } })) });
  const report = useQuery({ queryKey: queryKeys.calibrationReport(calibrationId), queryFn: async () => unwrap(await api.GET("/api/v1/calibrations/{calibration_id}/report", path)) });
  if (calibration.error) return <ProblemAlert error={calibration.error} action="Loading the calibration" />;
  if (!calibration.data) return <p className="loading">Loading…</p>;
  const c = calibration.data;
  const imported = c.method.endsWith("-import");
  const coverage = report.data?.image_coverage ?? [];
  const renamed = c.cameras.some((cam) => cam.file_name && cam.file_name !== cam.name);
  return (
    <section>
      <p className="crumbs"><Link to="/rigs">Rigs &amp; calibrations</Link> ›</p>
      <h1>Calibration #{c.id} <span className={`status status-${c.status}`}>{c.status}</span></h1>
      <p className="muted">{imported ? `Imported from ${c.source_name}` : `${c.method} · ${c.source_name}`} · rig {rig.data?.name ?? c.rig_id}</p>
      <CalibrationActions calibration={c} />
      <div className="columns">
        <div className="card">
          <h2>Quality report</h2>
          <ProblemAlert error={report.error} action="Loading the report" />
          {report.data && Object.keys(report.data.quality).length === 0 && (
            <p className="muted">{imported
              ? `${c.source_name} holds the cameras only, not the points they were calibrated from, so there are no reprojection or wand errors to show. Calibrate from a wand recording for those figures.`
              : "This calibration recorded no quality figures."}</p>
          )}
          {report.data && <FiguresTable figures={report.data.quality} />}
        </div>
        <div className="card">
          <h2>Camera map</h2>
          {report.data?.camera_map_url
            ? <img className="camera-map" alt="The cameras seen from above" src={`${API_BASE}/calibrations/${c.id}/report/camera-map.png`} />
            : <p className="muted">No camera map for this calibration.</p>}
        </div>
      </div>
      {report.data && (
        <div className="card" aria-label="Image coverage">
          <h2>Image coverage</h2>
          <p data-testid="coverage-note">{report.data.coverage_note}</p>
          {coverage.length > 0 && (
            <table className="card-table">
              <thead><tr><th>Camera</th><th>Cells covered</th></tr></thead>
              <tbody>
                {coverage.map((cov) => (
                  <tr key={cov.camera}><td>{cov.camera}</td><td className={cov.low ? "low" : undefined}>{Math.round(cov.share * 100)} %{cov.low ? " (low)" : ""}</td></tr>
                ))}
              </tbody>
            </table>
          )}
          {report.data.coverage_url && (
            <img className="coverage-picture" alt="Each camera's image, the covered cells shaded" src={`${API_BASE}/calibrations/${c.id}/report/coverage.png`} />
          )}
        </div>
      )}
      <h2>Cameras</h2>
      {renamed && <p className="muted">The file names these cameras otherwise; they were matched to the rig’s without case and punctuation.</p>}
      <table>
        <thead><tr><th>Camera</th>{renamed && <th>Name in the file</th>}<th>Image (px)</th><th>fx, fy (px)</th><th>Centre (px)</th><th>Translation (m)</th><th>Model</th></tr></thead>
        <tbody>
          {c.cameras.map((cam) => (
            <tr key={cam.name}>
              <td>{cam.name}</td>{renamed && <td>{cam.file_name ?? cam.name}</td>}<td>{cam.size_px.join(" × ")}</td><td>{cam.matrix[0][0].toFixed(1)}, {cam.matrix[1][1].toFixed(1)}</td>
              <td>{cam.matrix[0][2].toFixed(1)}, {cam.matrix[1][2].toFixed(1)}</td>
              <td>{cam.translation_m.map((v) => v.toFixed(3)).join(", ")}</td><td>{cam.fisheye ? "fisheye" : "pinhole"}</td>
            </tr>
          ))}
        </tbody>
      </table>
    </section>
  );
}
