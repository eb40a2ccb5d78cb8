#version 120
// Floor decals (shadows, trail, path, target ring) and the flag's pennant, one vertex
// layout of game.render.meshes.DECAL_STRIDE floats.
attribute vec3 a_pos;
attribute vec4 a_col;
attribute vec3 a_uvm;    // u, v, mode (see game.render.meshes MODE_*)
uniform mat4 u_vp;
uniform vec3 u_eye;
uniform vec3 u_fwd;
uniform vec2 u_fog;
varying vec4 v_col;
varying vec3 v_uvm;
varying float v_fog;
void main() {
    v_col = a_col;
    v_uvm = a_uvm;
    v_fog = smoothstep(u_fog.x, u_fog.y, dot(a_pos - u_eye, u_fwd));
    gl_Position = u_vp * vec4(a_pos, 1.0);
}
