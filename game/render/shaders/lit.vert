#version 120
// Lit capsules, one instance per bone or joint: the unit mesh's normal is also its
// offset from the axis (see game.render.meshes), placed between the instance's ends.
attribute vec4 a_vert;   // unit-capsule normal (bone frame) and end flag
attribute vec4 i_p0r;    // bone start, radius
attribute vec4 i_p1;     // bone end
attribute vec4 i_col;    // linear colour, glow
uniform mat4 u_vp;
uniform vec3 u_eye;
uniform vec3 u_fwd;      // unit view direction: fog uses depth along it, like the floor
uniform vec2 u_fog;
varying vec3 v_world;
varying vec3 v_normal;
varying vec4 v_col;
varying float v_fog;
void main() {
    vec3 p0 = i_p0r.xyz;
    vec3 axis = i_p1.xyz - p0;
    float len = length(axis);
    vec3 z = len > 1e-6 ? axis / len : vec3(0.0, 1.0, 0.0);
    vec3 helper = abs(z.y) < 0.99 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 x = normalize(cross(helper, z));
    vec3 y = cross(z, x);
    vec3 n = x * a_vert.x + y * a_vert.y + z * a_vert.z;
    v_world = mix(p0, i_p1.xyz, a_vert.w) + i_p0r.w * n;
    v_normal = n;
    v_col = i_col;
    v_fog = smoothstep(u_fog.x, u_fog.y, dot(v_world - u_eye, u_fwd));
    gl_Position = u_vp * vec4(v_world, 1.0);
}
