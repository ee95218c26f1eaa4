//! blurnav-render: Thin-lens renderer: luminance and depth with exact and fast depth of field.
