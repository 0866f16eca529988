// Builds the combined image from the five region layers: front-to-back "over" of the layers
// sorted by depth (premultiplied), nearest depth out. Exact for opaque layers; a translucent
// layer blends over the layers behind it.
uniform sampler2DArray u_colour;  // 5 layers, premultiplied RGBA
uniform sampler2DArray u_depth;   // 5 layers, window depth in [0, 1]
layout(location = 0) out vec4 o_colour;

void main() {
  ivec2 px = ivec2(gl_FragCoord.xy);
  float d[5];
  int order[5];
  int n = 0;
  for (int i = 0; i < 5; ++i) {
    float di = texelFetch(u_depth, ivec3(px, i), 0).r;
    if (di >= 1.0) continue;
    // Insertion sort, nearest first.
    int j = n;
    while (j > 0 && d[j - 1] > di) {
      d[j] = d[j - 1];
      order[j] = order[j - 1];
      --j;
    }
    d[j] = di;
    order[j] = i;
    ++n;
  }
  if (n == 0) discard;
  vec4 acc = vec4(0.0);
  for (int k = 0; k < n; ++k) {
    acc += (1.0 - acc.a) * texelFetch(u_colour, ivec3(px, order[k]), 0);
  }
  o_colour = acc;
  gl_FragDepth = d[0];
}
