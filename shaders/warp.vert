// Image-space correction (paper §5.2.3): one cage triangle of an anatomy region, placed at its
// deformed position (dst, px) and textured from its original position (src, px) in the layer.
uniform vec2 u_size;  // image size, px
layout(location = 0) in vec2 a_dst_px;
layout(location = 1) in vec2 a_src_px;
out vec2 v_src_uv;
void main() {
  v_src_uv = (a_src_px + 0.5) / u_size;
  // Image row v is GL row v (the renderer stores the image top in row 0).
  gl_Position = vec4((a_dst_px + 0.5) / u_size * 2.0 - 1.0, 0.0, 1.0);
}
