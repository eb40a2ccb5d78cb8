#version 120
// The sky band's interpolated vertex colour.
varying vec3 v_col;
void main() {
    gl_FragColor = vec4(v_col, 1.0);
}
