/** Which item of the main navigation a page belongs to, so that the item stays highlighted on the pages under it. */

export type NavSection = "subjects" | "rigs" | "admin";

/** The main navigation's items, in order: where each links to and the paths of the pages under it. */
const SECTIONS: { section: NavSection; prefixes: string[] }[] = [
  // sessions and trials (with their review and kinematics) belong to a subject
  { section: "subjects", prefixes: ["/subjects", "/sessions", "/trials"] },
  // a calibration belongs to a rig
  { section: "rigs", prefixes: ["/rigs", "/calibrations"] },
  { section: "admin", prefixes: ["/admin"] },
];

/** The section of `pathname` (`/trials/12/kinematics` → `subjects`), or null for a page under none. */
export function navSection(pathname: string): NavSection | null {
  const found = SECTIONS.find(({ prefixes }) => prefixes.some((p) => pathname === p || pathname.startsWith(`${p}/`)));
  return found?.section ?? null;
}
