#version 120
// A HUD rectangle in pixels (origin top-left, y down) mapped to clip space.
attribute vec2 a_corner;     // (0, 0) top-left .. (1, 1) bottom-right
uniform vec4 u_rect;         // x0, y0, x1, y1 in pixels, origin top-left
uniform vec2 u_screen;
varying vec2 v_uv;
void main() {
    vec2 px = mix(u_rect.xy, u_rect.zw, a_corner);
    v_uv = a_corner;
    gl_Position = vec4(px.x / u_screen.x * 2.0 - 1.0, 1.0 - px.y / u_screen.y * 2.0, 0.0, 1.0);
}
