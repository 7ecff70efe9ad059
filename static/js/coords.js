// World <-> canvas coordinates: the ONE place where the y-up world meets the y-down canvas.
//
// The world is `width` x `height` units with the origin at the bottom left and y pointing up
// (the original game's convention). A canvas has its origin at the top left and y pointing down,
// and its backing store is `devicePixelRatio` times its CSS size. Every other module converts
// through a Viewport, so a sign error can only live here (and is tested here).

/** A uniform scale that fits the world into a pixel area, centred, keeping the aspect ratio. */
export class Viewport {
  /**
   * @param {number} worldWidth world units across
   * @param {number} worldHeight world units high
   * @param {number} pixelWidth canvas backing-store pixels across
   * @param {number} pixelHeight canvas backing-store pixels high
   */
  constructor(worldWidth, worldHeight, pixelWidth, pixelHeight) {
    if (!(worldWidth > 0 && worldHeight > 0)) throw new RangeError('the world must have a positive size');
    this.worldWidth = worldWidth;
    this.worldHeight = worldHeight;
    this.pixelWidth = pixelWidth;
    this.pixelHeight = pixelHeight;
    this.scale = Math.min(pixelWidth / worldWidth, pixelHeight / worldHeight);
    // letterbox: centre the world when the pixel area has another aspect ratio
    this.offsetX = (pixelWidth - worldWidth * this.scale) / 2;
    this.offsetY = (pixelHeight - worldHeight * this.scale) / 2;
  }

  /** World point (y up) -> canvas pixel (y down). */
  toCanvas(x, y) {
    return [this.offsetX + x * this.scale, this.offsetY + (this.worldHeight - y) * this.scale];
  }

  /** Canvas pixel (y down) -> world point (y up). */
  toWorld(px, py) {
    return [(px - this.offsetX) / this.scale, this.worldHeight - (py - this.offsetY) / this.scale];
  }

  /** A world length in canvas pixels. */
  length(d) {
    return d * this.scale;
  }

  /**
   * A world angle (radians, counter-clockwise, y up) as a canvas rotation (clockwise on screen,
   * because the canvas y axis points down).
   */
  angle(theta) {
    return -theta;
  }
}

/**
 * A pointer event's position in canvas backing-store pixels. `rect` is the canvas's
 * getBoundingClientRect() (CSS pixels); the backing store may be larger (devicePixelRatio).
 */
export function clientToCanvas(clientX, clientY, rect, canvasWidth, canvasHeight) {
  const sx = rect.width > 0 ? canvasWidth / rect.width : 1;
  const sy = rect.height > 0 ? canvasHeight / rect.height : 1;
  return [(clientX - rect.left) * sx, (clientY - rect.top) * sy];
}

/** A pointer event's position in world coordinates (y up), for a canvas drawn with `viewport`. */
export function clientToWorld(clientX, clientY, rect, viewport) {
  const [px, py] = clientToCanvas(clientX, clientY, rect, viewport.pixelWidth, viewport.pixelHeight);
  return viewport.toWorld(px, py);
}

/** The inverse of clientToWorld: where a world point is on the page (CSS pixels), e.g. to click it in a test. */
export function worldToClient(x, y, rect, viewport) {
  const [px, py] = viewport.toCanvas(x, y);
  return [rect.left + (px * rect.width) / viewport.pixelWidth, rect.top + (py * rect.height) / viewport.pixelHeight];
}

/**
 * The largest CSS size with the world's aspect ratio that fits in `availWidth` x `availHeight`.
 * Returns {cssWidth, cssHeight, pixelWidth, pixelHeight}: set the canvas's style size to the CSS
 * size and its width/height attributes to the pixel size, so lines stay sharp on high-DPI screens.
 */
export function fitSize(worldWidth, worldHeight, availWidth, availHeight, dpr = 1) {
  const s = Math.max(0, Math.min(availWidth / worldWidth, availHeight / worldHeight));
  const cssWidth = Math.floor(worldWidth * s);
  const cssHeight = Math.floor(worldHeight * s);
  const ratio = dpr > 0 && Number.isFinite(dpr) ? dpr : 1;
  return {
    cssWidth,
    cssHeight,
    pixelWidth: Math.max(1, Math.round(cssWidth * ratio)),
    pixelHeight: Math.max(1, Math.round(cssHeight * ratio)),
  };
}
