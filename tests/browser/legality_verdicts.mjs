// Client verdicts for the JS/Python legality agreement test (tests/browser/test_legality_agreement.py).
// Reads {levels: [{level, tool, points: [[x, y], ...]}, ...]} from the file named on the command line and
// prints [[legal, clearance], ...] per case, in order, as JSON on stdout.
import { readFileSync } from 'node:fs';
import { checkPlacement, sceneShapes } from '../../static/js/geometry.js';

const input = JSON.parse(readFileSync(process.argv[2], 'utf8'));
const out = input.cases.map(({ level, tool, points }) => {
  const shapes = sceneShapes(level);
  return points.map(([x, y]) => {
    const v = checkPlacement(level, tool, x, y, shapes);
    // JSON has no Infinity: a far-away tool reports a large clearance instead
    return [v.legal, Number.isFinite(v.clearance) ? v.clearance : 1e9];
  });
});
process.stdout.write(JSON.stringify(out));
