// Where the level screen's parts go and how large the scene is drawn.
//
// Two arrangements. "stacked" (the original game's): title and instruction above the scene, the tools
// beside it (or below it in a narrow window), status and buttons underneath, all of it fitted into the
// window. "compact": the scene takes the window's height and everything else goes in a column beside it;
// used when fitting everything above and below would shrink the scene under MIN_STACKED_PX (a short
// window: 200 % zoom, a phone held sideways), so that zooming in never makes the puzzle smaller.

import { toolPolygons } from './geometry.js';

/** Below this drawn size (CSS px; the original game's scene is 600) the text moves beside the scene. */
export const MIN_STACKED_PX = 480;
/** Width (CSS px) kept for the column beside the scene in the compact arrangement. */
export const COMPACT_COLUMN_PX = 224;
/** The smallest tool button (CSS px), the usual minimum touch target. */
export const MIN_TOOL_PX = 44;

/** The extent (world units) of the largest tool, so all three are drawn in equal boxes at scene scale. */
export function toolExtent(level) {
  let w = 0;
  let h = 0;
  for (const tool of Object.keys(level.tools)) {
    const pts = toolPolygons(level, tool, 0, 0).flat();
    const xs = pts.map((p) => p[0]);
    const ys = pts.map((p) => p[1]);
    w = Math.max(w, Math.max(...xs) - Math.min(...xs));
    h = Math.max(h, Math.max(...ys) - Math.min(...ys));
  }
  return [w, h];
}

/**
 * The arrangement and the scene scale (CSS px per world unit).
 *
 * @param {number} availW window width (CSS px)
 * @param {number} availH window height (CSS px)
 * @param {{width: number, height: number}} world
 * @param {number[]} extent the largest tool's [width, height] (world units)
 * @param {number} chrome the height of everything but the stage in the stacked arrangement (CSS px)
 * @param {number} [outside] the height of what is outside the level screen (a banner, the page padding)
 * @returns {{layout: 'stacked'|'compact', panel: 'side'|'below', scale: number}}
 */
export function chooseLayout(availW, availH, world, extent, chrome, outside = 16) {
  const pad = 40;
  const side = Math.min((availW - pad) / (world.width + extent[0] + 20), (availH - chrome) / world.height);
  const below = Math.min((availW - pad) / world.width, (availH - chrome - pad) / (world.height + extent[1] + 20));
  const stacked = side >= below ? { layout: 'stacked', panel: 'side', scale: side } : { layout: 'stacked', panel: 'below', scale: below };
  const compact = {
    layout: 'compact',
    panel: 'side',
    scale: Math.min((availW - pad - COMPACT_COLUMN_PX) / world.width, (availH - outside - 8) / world.height),
  };
  const best = stacked.scale * world.height >= MIN_STACKED_PX || stacked.scale >= compact.scale ? stacked : compact;
  return { ...best, scale: Math.max(0.2, best.scale) };
}
