// Writes the structure index for picking.
flat in int v_structure;
layout(location = 0) out int o_structure;
void main() { o_structure = v_structure; }
