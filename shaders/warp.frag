// The warped layer sampled bilinearly, with a depth for the layering (paper §5.3) so that the
// depth test keeps, per pixel, the nearest valid region: the layer's own rendered depth warped
// with it, or the paper's synthetic depth, the front of the nearest of the region's cylinders.
// Invalid (empty) samples are discarded.
uniform sampler2DArray u_layers;
uniform sampler2DArray u_layer_depths;  // the layers' own window depth
uniform int u_occlusion;  // 0: the layer's rendered depth, warped with it; 1: the paper's cylinders
uniform int u_layer;
uniform int u_link_count;
uniform vec4 u_links[8];  // (ua, va, ub, vb), px
uniform vec2 u_z[8];      // depth at a and b, m
uniform float u_radius[8];  // m, per link
uniform float u_focal;    // px
uniform float u_far;      // m: gl_FragDepth = z / far
in vec2 v_src_uv;
layout(location = 0) out vec4 o_colour;
void main() {
  vec4 c = texture(u_layers, vec3(v_src_uv, float(u_layer)));
  if (c.a <= 0.0) discard;
  if (u_occlusion == 0) {
    gl_FragDepth = texture(u_layer_depths, vec3(v_src_uv, float(u_layer))).r;
    o_colour = c;
    return;
  }
  vec2 p = gl_FragCoord.xy - 0.5;
  float best = u_far;
  for (int i = 0; i < u_link_count; ++i) {
    vec2 a = u_links[i].xy, b = u_links[i].zw;
    vec2 ab = b - a;
    float len2 = dot(ab, ab);
    float t = len2 > 1e-6 ? clamp(dot(p - a, ab) / len2, 0.0, 1.0) : 0.0;
    float d = length(p - (a + t * ab));
    float z = mix(u_z[i].x, u_z[i].y, t);
    if (z <= 0.0) continue;
    float r_px = u_radius[i] * u_focal / z;
    float q = d / r_px;
    float depth = q < 1.0 ? z - u_radius[i] * sqrt(1.0 - q * q) : z + (d - r_px) * z / u_focal;
    best = min(best, depth);
  }
  gl_FragDepth = clamp(best / u_far, 0.0, 1.0);
  o_colour = c;
}
