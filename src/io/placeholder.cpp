// placeholder so the module target has a source; replaced by real code
