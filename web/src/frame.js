// frame.js: what both viewers (main.js's flat Viewer, globe.js's GlobeViewer) do to draw a frame:
// the canvas at the view's size, the render target at 1/scale of it (a coarse preview while the
// view moves), one draw, and a wait for the GPU. The viewer gives prepare(), size, canvas,
// renderer, scene, camera3, gl and uniforms.pixelScale.

// Draws one frame of viewer v (scale > 1: a coarse preview) and waits for the GPU; returns
// milliseconds.
export function drawFrame(v, scale = 1) {
  const start = performance.now();
  v.prepare();
  const [w, h] = v.size;
  v.canvas.style.width = `${w}px`;
  v.canvas.style.height = `${h}px`;
  v.renderer.setSize(Math.max(1, Math.round(w / scale)), Math.max(1, Math.round(h / scale)), false);
  v.uniforms.pixelScale.value = w / Math.max(1, Math.round(w / scale));
  v.renderer.render(v.scene, v.camera3);
  v.gl.readPixels(0, 0, 1, 1, v.gl.RGBA, v.gl.UNSIGNED_BYTE, new Uint8Array(4));  // wait for it
  const ms = performance.now() - start;
  if (scale === 1) {
    v.lastFrameMs = ms;
    v.frames += 1;
  }
  document.getElementById("status").textContent = `${w}x${h}${scale === 1 ? "" : " (preview)"}: ${ms.toFixed(0)} ms`;
  return ms;
}
