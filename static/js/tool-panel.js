// The three tools as buttons, each drawn to the scene's scale in an equal box (never a smaller touch
// target than MIN_TOOL_PX).

import { Viewport, fitSize } from './coords.js';
import { toolPolygons } from './geometry.js';
import { MIN_TOOL_PX } from './layout.js';
import { drawBody, toolBody } from './scene.js';

export class ToolPanel {
  /**
   * @param {HTMLElement} container the [data-role=tools] element
   * @param {(tool: string) => void} onPick called with the tool whose button was pressed
   */
  constructor(container, onPick) {
    this.container = container;
    this.onPick = onPick;
    this.canvases = {};
  }

  /** One button per tool of the level, none pressed. */
  build(level) {
    this.level = level;
    this.container.replaceChildren();
    this.canvases = {};
    Object.keys(level.tools).forEach((tool, i) => {
      const b = document.createElement('button');
      b.type = 'button';
      b.className = 'tool';
      b.dataset.tool = tool;
      b.setAttribute('aria-pressed', 'false');
      b.setAttribute('aria-label', `Tool ${i + 1}`);
      const cv = document.createElement('canvas');
      cv.setAttribute('aria-hidden', 'true');
      b.append(cv);
      b.addEventListener('click', () => this.onPick(tool));
      this.container.append(b);
      this.canvases[tool] = cv;
    });
  }

  buttons() {
    return this.container.querySelectorAll('button.tool');
  }

  /** Mark the selected tool's button (null: none). */
  press(selected) {
    for (const b of this.buttons()) b.setAttribute('aria-pressed', String(b.dataset.tool === selected));
  }

  disable(disabled) {
    for (const b of this.buttons()) b.disabled = disabled;
  }

  /** Draw every tool at `scale` CSS px per world unit, centred in a box the size of the largest (`extent`). */
  draw(extent, scale, dpr) {
    const [ew, eh] = extent;
    // the button adds 12 px of padding and border around the drawing
    const toolScale = Math.max(scale, (MIN_TOOL_PX - 12) / Math.min(ew + 10, eh + 10));
    const box = fitSize(ew + 10, eh + 10, (ew + 10) * toolScale, (eh + 10) * toolScale, dpr);
    for (const [tool, cv] of Object.entries(this.canvases)) {
      cv.style.width = `${box.cssWidth}px`;
      cv.style.height = `${box.cssHeight}px`;
      cv.width = box.pixelWidth;
      cv.height = box.pixelHeight;
      const vp = new Viewport(ew + 10, eh + 10, box.pixelWidth, box.pixelHeight);
      const pts = toolPolygons(this.level, tool, 0, 0).flat();
      const cx = (Math.min(...pts.map((p) => p[0])) + Math.max(...pts.map((p) => p[0]))) / 2;
      const cy = (Math.min(...pts.map((p) => p[1])) + Math.max(...pts.map((p) => p[1]))) / 2;
      const g = cv.getContext('2d');
      g.clearRect(0, 0, cv.width, cv.height);
      drawBody(g, vp, toolBody(this.level, tool, (ew + 10) / 2 - cx, (eh + 10) / 2 - cy));
    }
  }
}
