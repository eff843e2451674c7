/** How an imported calibration's cameras were matched to the rig's, in words. */

/** "cam_01 → cam01, …" where the file named a camera otherwise than the rig; "same names" when it did not. */
export function cameraMapping(cameras: { name: string; file_name?: string | null }[]): string {
  const renamed = cameras.filter((c) => c.file_name && c.file_name !== c.name);
  if (renamed.length === 0) return "same names";
  return renamed.map((c) => `${c.file_name} → ${c.name}`).join(", ");
}
