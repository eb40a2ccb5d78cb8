#version 120
// llvmpipe evaluates pow() slowly, so this avoids it: colours arrive linearised with
// gamma 2 (squared on the CPU) and leave through sqrt(); the specular power is repeated
// squaring.
uniform vec3 u_eye;
uniform vec3 u_sun_dir;
uniform vec3 u_sun_col;
uniform vec3 u_sky_col;
uniform vec3 u_ground_col;
uniform vec3 u_fog_col;
varying vec3 v_world;
varying vec3 v_normal;
varying vec4 v_col;
varying float v_fog;
void main() {
    vec3 N = normalize(v_normal);
    vec3 V = normalize(u_eye - v_world);
    float ndl = dot(N, u_sun_dir);
    // Wrapped diffuse keeps the shadow side readable; hemisphere ambient gives sky-blue tops
    // and warm floor bounce underneath.
    float wrap = max((ndl + 0.35) * (1.0 / 1.35), 0.0);
    vec3 hemi = mix(u_ground_col, u_sky_col, 0.5 + 0.5 * N.y);
    // Cheap ambient occlusion: surfaces near the floor see less sky.
    float ao = mix(0.45, 1.0, clamp(v_world.y * (1.0 / 0.45), 0.0, 1.0));
    float sh = max(dot(N, normalize(u_sun_dir + V)), 0.0);
    sh *= sh; sh *= sh; sh *= sh; sh *= sh; sh *= sh;       // ^32
    float spec = ndl > 0.0 ? 0.4 * sh : 0.0;
    float rim = 1.0 - max(dot(N, V), 0.0);
    rim = 0.3 * rim * rim * rim;
    vec3 albedo = v_col.rgb;
    vec3 lin = albedo * (hemi * (0.55 * ao) + u_sun_col * (0.95 * wrap) + v_col.a)
             + u_sun_col * spec + u_sky_col * (rim * ao);
    gl_FragColor = vec4(mix(sqrt(lin), u_fog_col, v_fog), 1.0);
}
