//! Two fixes to plotters 0.3.7's pixel rendering, for the PNG figures. Its ab_glyph text
//! leaves out each glyph's left side bearing, so narrow glyphs pull their neighbours apart
//! ("1 0.0 N" for "10.0 N"); and a polyline wider than one pixel becomes one polygon whose
//! joins at sharp turns (a spike in the data) shoot far out of the chart. [`Raster`] wraps a
//! pixel backend, draws text glyph by glyph at each outline's own bounds, and wide lines as
//! segments with round joins; every other call passes through unchanged.

use ab_glyph::{point, Font, FontRef, PxScale, ScaleFont};
use plotters::prelude::BitMapBackend;
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind, FontStyle,
};

/// A picture's pixels (RGB, 8 bits each), drawn by plotters into memory and written as a PNG
/// by the `png` crate.
pub struct PngCanvas {
    pixels: Vec<u8>,
    size: (u32, u32),
}

impl PngCanvas {
    pub fn new(size: (u32, u32)) -> Self {
        PngCanvas {
            pixels: vec![0; size.0 as usize * size.1 as usize * 3],
            size,
        }
    }

    /// The backend that draws into this canvas, with [`Raster`]'s text and wide lines.
    pub fn backend(&mut self) -> Result<Raster<BitMapBackend<'_>>, ab_glyph::InvalidFont> {
        Raster::new(BitMapBackend::with_buffer(&mut self.pixels, self.size))
    }

    /// Writes the pixels to `path` as an 8-bit RGB PNG.
    pub fn write(&self, path: &std::path::Path) -> Result<(), String> {
        let file = std::fs::File::create(path).map_err(|e| e.to_string())?;
        let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), self.size.0, self.size.1);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(|e| e.to_string())?;
        writer.write_image_data(&self.pixels).map_err(|e| e.to_string())?;
        writer.finish().map_err(|e| e.to_string())
    }
}

/// A pixel backend whose text is drawn with the bundled DejaVu Sans.
pub struct Raster<B> {
    inner: B,
    regular: FontRef<'static>,
    bold: FontRef<'static>,
}

impl<B: DrawingBackend> Raster<B> {
    pub fn new(inner: B) -> Result<Self, ab_glyph::InvalidFont> {
        Ok(Raster {
            inner,
            regular: FontRef::try_from_slice(dejavu::sans::regular())?,
            bold: FontRef::try_from_slice(dejavu::sans::bold())?,
        })
    }

    fn font(&self, style: FontStyle) -> &FontRef<'static> {
        match style {
            FontStyle::Bold => &self.bold,
            _ => &self.regular,
        }
    }

    /// Width (advances and kerning) and height of `text`; the height is what plotters
    /// reserves for a line of text (size / 1.24), so layouts do not move.
    fn measure(&self, text: &str, style: FontStyle, size: f64) -> (i32, i32) {
        let font = self.font(style).as_scaled(PxScale::from(size as f32));
        let mut width = 0.0;
        let mut prev = None;
        for c in text.chars() {
            let id = font.glyph_id(c);
            if let Some(p) = prev {
                width += font.kern(p, id);
            }
            width += font.h_advance(id);
            prev = Some(id);
        }
        (width.round() as i32, (size / 1.24) as i32)
    }
}

impl<B: DrawingBackend> DrawingBackend for Raster<B> {
    type ErrorType = B::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.inner.get_size()
    }
    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.ensure_prepared()
    }
    fn present(&mut self) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.present()
    }
    fn draw_pixel(&mut self, point: BackendCoord, color: BackendColor) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.draw_pixel(point, color)
    }
    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.draw_line(from, to, style)
    }
    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.draw_rect(upper_left, bottom_right, style, fill)
    }
    /// Wide lines as separate segments, a filled circle at each joint.
    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        let width = style.stroke_width();
        if width <= 1 {
            return self.inner.draw_path(path, style);
        }
        let mut prev: Option<BackendCoord> = None;
        for p in path {
            match prev {
                Some(q) if q == p => continue,
                Some(q) => {
                    self.inner.draw_line(q, p, style)?;
                    self.inner.draw_circle(p, width / 2, &style.color(), true)?;
                }
                None => {}
            }
            prev = Some(p);
        }
        Ok(())
    }
    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.draw_circle(center, radius, style, fill)
    }
    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.fill_polygon(vert, style)
    }
    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.blit_bitmap(pos, size, src)
    }

    fn estimate_text_size<S: BackendTextStyle>(
        &self,
        text: &str,
        style: &S,
    ) -> Result<(u32, u32), DrawingErrorKind<B::ErrorType>> {
        let (w, h) = self.measure(text, style.style(), style.size());
        Ok((w.max(0) as u32, h.max(0) as u32))
    }

    /// As plotters' default (anchor, then rotation), with the glyphs placed correctly.
    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        let (width, height) = self.measure(text, style.style(), style.size());
        let dx = match style.anchor().h_pos {
            HPos::Left => 0,
            HPos::Right => -width,
            HPos::Center => -width / 2,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0,
            VPos::Center => -height / 2,
            VPos::Bottom => -height,
        };
        let font = self.font(style.style()).clone();
        let scaled = font.as_scaled(PxScale::from(style.size() as f32));
        // The glyphs' ink centred on the line's box.
        let baseline = height as f32 / 2.0 + (scaled.ascent() + scaled.descent()) / 2.0;
        let trans = style.transform();
        let mut pixels = Vec::new();
        let mut x = 0.0;
        let mut prev = None;
        for c in text.chars() {
            let id = scaled.glyph_id(c);
            if let Some(p) = prev {
                x += scaled.kern(p, id);
            }
            let glyph = id.with_scale_and_position(scaled.scale(), point(x, baseline));
            if let Some(outline) = font.outline_glyph(glyph) {
                let b = outline.px_bounds();
                outline.draw(|gx, gy, coverage| {
                    pixels.push((b.min.x as i32 + gx as i32, b.min.y as i32 + gy as i32, coverage));
                });
            }
            x += scaled.h_advance(id);
            prev = Some(id);
        }
        for (px, py, coverage) in pixels {
            let (tx, ty) = trans.transform(px + dx, py + dy);
            let ink = BackendColor {
                alpha: color.alpha * f64::from(coverage.clamp(0.0, 1.0)),
                rgb: color.rgb,
            };
            self.inner.draw_pixel((pos.0 + tx, pos.1 + ty), ink)?;
        }
        Ok(())
    }
}
