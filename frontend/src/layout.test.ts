/**
 * The front end's layout, checked on the sources: a feature folder imports no other feature (what two
 * features share lives in `api/` or `components/`), the shared folders import no feature (only `app/`,
 * which assembles the pages, does), and every query key comes from `api/queryKeys.ts`.
 */
import { readdirSync, readFileSync } from "node:fs";
import { dirname, join, relative, resolve, sep } from "node:path";
import { fileURLToPath } from "node:url";
import { describe, expect, it } from "vitest";

const SRC = dirname(fileURLToPath(import.meta.url));
const FEATURES = join(SRC, "features");
const QUERY_KEYS = join(SRC, "api", "queryKeys.ts");
/** A query key written out as an array where a query, a filter or a cache write takes one. */
const INLINE_KEY = /\bqueryKey\s*:\s*\[|\b[gs]etQueryData\(\s*\[/;

/** Every TypeScript source under `folder`, as absolute paths. */
function sources(folder: string): string[] {
  return readdirSync(folder, { recursive: true, encoding: "utf8" })
    .filter((name) => /\.tsx?$/.test(name) && !name.endsWith(".d.ts"))
    .map((name) => join(folder, name));
}

/** The relative module specifiers a source imports or re-exports (static, side-effect and dynamic imports). */
function relativeImports(text: string): string[] {
  const pattern = /(?:\bfrom\s*|\bimport\s*\(\s*|^\s*import\s+)["'](\.{1,2}\/[^"']*)["']/gm;
  return [...text.matchAll(pattern)].map((match) => match[1]);
}

/** The feature folder `path` lies in, or null outside `features/`. */
function featureOf(path: string): string | null {
  const inside = relative(FEATURES, path);
  return inside.startsWith("..") ? null : inside.split(sep)[0];
}

/** "from → to" for each import of `files` that `forbidden(from, to)` refuses. */
function violations(files: string[], forbidden: (from: string, to: string) => boolean): string[] {
  return files.flatMap((file) => relativeImports(readFileSync(file, "utf8"))
    .map((specifier) => resolve(dirname(file), specifier))
    .filter((target) => forbidden(file, target))
    .map((target) => `${relative(SRC, file)} → ${relative(SRC, target)}`));
}

describe("relativeImports", () => {
  it("finds imports, re-exports, side-effect and dynamic imports, not packages", () => {
    const text = [
      'import { a } from "../x/a";', 'import type { B } from "./b";', 'export { c } from "../../c";',
      'import "./styles.css";', 'const d = await import("../d");', 'import { useState } from "react";',
      "import {\n  e,\n} from '../e';",
    ].join("\n");
    expect(relativeImports(text)).toEqual(["../x/a", "./b", "../../c", "./styles.css", "../d", "../e"]);
  });
});

describe("inline query keys", () => {
  it("are found in queries, invalidations and cache writes", () => {
    for (const text of ['useQuery({ queryKey: ["trial", id], queryFn })', 'invalidateQueries({ queryKey: ["rigs"] })',
                        'setQueryData(["me"], null)']) expect(INLINE_KEY.test(text)).toBe(true);
    expect(INLINE_KEY.test("useQuery({ queryKey: queryKeys.trial(id), queryFn })")).toBe(false);
  });
});

describe("layout", () => {
  it("has feature folders to check", () => {
    expect(new Set(sources(FEATURES).map(featureOf)).size).toBeGreaterThan(3);
  });

  it("a feature imports no other feature", () => {
    const crossing = violations(sources(FEATURES), (from, to) => {
      const target = featureOf(to);
      return target !== null && target !== featureOf(from);
    });
    expect(crossing).toEqual([]);
  });

  it("every query key comes from the factory", () => {
    const inline = sources(SRC).filter((file) => file !== QUERY_KEYS && !file.endsWith("layout.test.ts")
                                                 && INLINE_KEY.test(readFileSync(file, "utf8")));
    expect(inline.map((file) => relative(SRC, file))).toEqual([]);
  });

  it("the shared folders import no feature", () => {
    const shared = sources(SRC).filter((file) => featureOf(file) === null && !relative(SRC, file).startsWith(`app${sep}`));
    expect(violations(shared, (_, to) => featureOf(to) !== null)).toEqual([]);
  });
});
