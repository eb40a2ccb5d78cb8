#version 120
// The room's obstacles: static triangles with a normal and a linear colour per vertex
// (game.render.room). Fog and the cut-away are per pixel in solid.frag: a wall is metres long.
attribute vec3 a_pos;
attribute vec3 a_normal;
attribute vec3 a_col;    // linear colour (sRGB squared)
uniform mat4 u_vp;
varying vec3 v_world;
varying vec3 v_normal;
varying vec3 v_col;
void main() {
    v_world = a_pos;
    v_normal = a_normal;
    v_col = a_col;
    gl_Position = u_vp * vec4(a_pos, 1.0);
}
