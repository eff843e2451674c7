/**
 * The kinematics page's static check (issue 29): what the static trial (or standing window) measured beside
 * the limits of its warnings — the posture read from its markers before IK and the pose OpenSim solved, the
 * pelvis's marker widths against the trial's, its length — a value beyond its limit marked where its warning
 * (shown above the table) names it.
 */
import type { KinematicsDocument } from "../../api/types";
import { signedText, staticCheck, type SideAngle } from "./staticCheck";

function Beyond({ on, children }: { on: boolean; children: string }) {
  return on
    ? <td className="beyond-limit" data-beyond="true"><strong>{children}</strong> <span className="beyond-note">beyond the limit</span></td>
    : <td>{children}</td>;
}

function Angle({ side }: { side: SideAngle }) {
  return <Beyond on={side.beyond}>{signedText(side.measuredDeg)}</Beyond>;
}

export function StaticCheck({ doc }: { doc: KinematicsDocument }) {
  const check = staticCheck(doc.static, doc.warnings);
  if (!check) return null;
  const limit = (value: number | null, digits: number) => (value === null ? "—" : `±${value.toFixed(digits)}`);
  return (
    <section aria-labelledby="static-check-title" data-testid="static-check">
      <h2 id="static-check-title">Static pose check</h2>
      <p className="muted">
        What the {doc.static.source === "static-trial" ? "static trial" : "still window"} the model was scaled from
        measured, before inverse kinematics, beside the limits of its warnings. It lasts{" "}
        <span className={check.tooShort ? "beyond-limit" : undefined} data-testid="static-duration">
          {check.durationS.toFixed(2)} s{check.minDurationS !== null ? ` (at least ${check.minDurationS} s)` : ""}
          {check.tooShort ? " — shorter than the least length" : ""}
        </span>.
      </p>
      <div className="columns">
        {check.posture && (
          <div className="table-scroll">
            <table aria-label="Static posture" className="card-table">
              <caption>Static posture (degrees): measured from the markers, limit, and the pose OpenSim solved with the joints held at 0°</caption>
              <thead><tr><th>Joint</th><th>Right (°)</th><th>Left (°)</th><th>Limit (°)</th><th>Solved right / left (°)</th></tr></thead>
              <tbody>
                {check.posture.map((row) => (
                  <tr key={row.joint}>
                    <td>{row.label}</td><Angle side={row.right} /><Angle side={row.left} /><td>{limit(row.limitDeg, 0)}</td>
                    <td>{signedText(row.right.solvedDeg)} / {signedText(row.left.solvedDeg)}</td>
                  </tr>
                ))}
              </tbody>
            </table>
            <p className="muted">Marker-derived axes, not the model’s: an upright stance reads up to about 20° here. The limits are above what upright statics read.</p>
          </div>
        )}
        {check.pelvis && (
          <div className="table-scroll">
            <table aria-label="Pelvis marker widths" className="card-table">
              <caption>Pelvis marker widths (mm): the static against the trial; the pelvis is rigid, so they should agree</caption>
              <thead><tr><th>Width</th><th>Static (mm)</th><th>Trial (mm)</th><th>Difference (mm)</th><th>Limit (mm)</th></tr></thead>
              <tbody>
                {check.pelvis.map((row) => (
                  <tr key={row.width}>
                    <td>{row.width}</td><td>{row.staticMm?.toFixed(1) ?? "—"}</td><td>{row.trialMm?.toFixed(1) ?? "—"}</td>
                    <Beyond on={row.beyond}>{signedText(row.differenceMm)}</Beyond><td>{limit(row.limitMm, 0)}</td>
                  </tr>
                ))}
              </tbody>
            </table>
          </div>
        )}
      </div>
      {!check.posture && <p className="muted" data-testid="no-posture">This marker set has no pelvis, epicondyle and malleolus landmarks: the posture is not measured from the markers.</p>}
    </section>
  );
}
