// Colour scales of the figures (matplotlib's viridis and RdBu), sampled at 11 stops.
"use strict";

const COLOUR_STOPS = {
  viridis: ["#440154", "#482475", "#414487", "#355f8d", "#2a788e", "#21918c",
            "#22a884", "#44bf70", "#7ad151", "#bddf26", "#fde725"],
  RdBu_r: ["#053061", "#2166ac", "#4393c3", "#92c5de", "#d1e5f0", "#f7f7f7",
           "#fddbc7", "#f4a582", "#d6604d", "#b2182b", "#67001f"],
};
const NO_SOLUTION_COLOUR = "#ff7f0e";
const EMPTY_COLOUR = "#f2f2f2";

function hexToRgb(hex) {
  const value = parseInt(hex.slice(1), 16);
  return [(value >> 16) & 255, (value >> 8) & 255, value & 255];
}

// A function from a value to a CSS colour, on the fixed range of a figure's scale.
function colourScale(scale) {
  const reversed = scale.cmap.endsWith("_r") && !(scale.cmap in COLOUR_STOPS);
  const name = reversed ? scale.cmap.slice(0, -2) : scale.cmap;
  const stops = (COLOUR_STOPS[name] || COLOUR_STOPS.viridis).map(hexToRgb);
  const span = scale.vmax - scale.vmin || 1;
  return (value) => {
    let share = Math.min(Math.max((value - scale.vmin) / span, 0), 1);
    if (reversed) share = 1 - share;
    const position = share * (stops.length - 1);
    const low = Math.floor(position);
    const high = Math.min(low + 1, stops.length - 1);
    const mix = position - low;
    const rgb = stops[low].map((channel, i) => Math.round(channel + (stops[high][i] - channel) * mix));
    return `rgb(${rgb[0]},${rgb[1]},${rgb[2]})`;
  };
}
