#version 120
// The floor: one large quad centred under the eye.
attribute vec2 a_xz;     // unit square corner
uniform vec3 u_eye;
uniform float u_half;
uniform mat4 u_vp;
varying vec2 v_xz;
void main() {
    // Centred under the eye, so the far edge is equally far in every direction.
    v_xz = u_eye.xz + a_xz * u_half;
    gl_Position = u_vp * vec4(v_xz.x, 0.0, v_xz.y, 1.0);
}
