//! PLY meshes: ASCII and binary (little or big endian). Reads the `vertex` element's
//! `x`, `y`, `z` (any numeric type; other properties skipped) and the `face` element's
//! index list (`vertex_indices` or `vertex_index`); skips other elements. Errors name the
//! header line or the byte offset.

use crate::meshes::mesh::{Fan, Mesh, MeshError};

/// Most elements of one kind accepted before allocating (a file's own counts are checked
/// against its size as well).
const MAX_COUNT: usize = 50_000_000;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Self> {
        Some(match name {
            "char" | "int8" => Self::I8,
            "uchar" | "uint8" => Self::U8,
            "short" | "int16" => Self::I16,
            "ushort" | "uint16" => Self::U16,
            "int" | "int32" => Self::I32,
            "uint" | "uint32" => Self::U32,
            "float" | "float32" => Self::F32,
            "double" | "float64" => Self::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Property {
    Scalar(String, Scalar),
    List(String, Scalar, Scalar),
}

#[derive(Debug, Clone, PartialEq)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Encoding {
    Ascii,
    Little,
    Big,
}

/// Reads values from the body, ASCII tokens or binary.
struct Body<'a> {
    bytes: &'a [u8],
    pos: usize,
    encoding: Encoding,
    name: &'a str,
}

impl Body<'_> {
    fn error(&self, message: String) -> MeshError {
        MeshError::Binary {
            path: self.name.to_string(),
            offset: self.pos,
            message,
        }
    }

    fn token(&mut self) -> Option<&str> {
        while self.pos < self.bytes.len() && self.bytes[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        let start = self.pos;
        while self.pos < self.bytes.len() && !self.bytes[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        (self.pos > start)
            .then(|| std::str::from_utf8(&self.bytes[start..self.pos]).ok())
            .flatten()
    }

    fn value(&mut self, scalar: Scalar) -> Result<f64, MeshError> {
        if self.encoding == Encoding::Ascii {
            let at = self.pos;
            let token = self.token().map(str::to_string);
            return token
                .as_deref()
                .and_then(|t| t.parse::<f64>().ok())
                .ok_or_else(|| MeshError::Binary {
                    path: self.name.to_string(),
                    offset: at,
                    message: format!("expected a number, found {:?}", token.unwrap_or_default()),
                });
        }
        let size = scalar.size();
        let Some(raw) = self.bytes.get(self.pos..self.pos + size) else {
            return Err(self.error(format!("file ends inside a {size}-byte value")));
        };
        let mut b = [0u8; 8];
        b[..size].copy_from_slice(raw);
        if self.encoding == Encoding::Big {
            b[..size].reverse();
        }
        self.pos += size;
        Ok(match scalar {
            Scalar::I8 => f64::from(b[0] as i8),
            Scalar::U8 => f64::from(b[0]),
            Scalar::I16 => f64::from(i16::from_le_bytes([b[0], b[1]])),
            Scalar::U16 => f64::from(u16::from_le_bytes([b[0], b[1]])),
            Scalar::I32 => f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Scalar::U32 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Scalar::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Scalar::F64 => f64::from_le_bytes(b),
        })
    }
}

fn header(bytes: &[u8], name: &str) -> Result<(Encoding, Vec<Element>, usize), MeshError> {
    let err = |line: usize, message: String| MeshError::at_line(name, line, message);
    let end = bytes
        .windows(10)
        .position(|w| w == b"end_header")
        .ok_or_else(|| err(1, "no `end_header` line".into()))?;
    let body_start = bytes[end..]
        .iter()
        .position(|&b| b == b'\n')
        .map_or(bytes.len(), |p| end + p + 1);
    let text =
        std::str::from_utf8(&bytes[..end]).map_err(|_| err(1, "header is not text".into()))?;
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    for (number, raw) in text.lines().enumerate() {
        let line = number + 1;
        let fields: Vec<&str> = raw.split_whitespace().collect();
        match fields.as_slice() {
            ["ply"] if line == 1 => {}
            _ if line == 1 => return Err(err(1, "does not start with `ply`".into())),
            ["format", kind, "1.0"] => {
                encoding = Some(match *kind {
                    "ascii" => Encoding::Ascii,
                    "binary_little_endian" => Encoding::Little,
                    "binary_big_endian" => Encoding::Big,
                    other => return Err(err(line, format!("unknown format `{other}`"))),
                })
            }
            ["element", element, count] => {
                let count = count
                    .parse::<usize>()
                    .ok()
                    .filter(|&c| c <= MAX_COUNT)
                    .ok_or_else(|| {
                        err(
                            line,
                            format!("element count `{count}` is not a plausible size"),
                        )
                    })?;
                elements.push(Element {
                    name: element.to_string(),
                    count,
                    properties: Vec::new(),
                });
            }
            ["property", "list", count_type, item_type, property] => {
                let (Some(c), Some(i)) = (Scalar::parse(count_type), Scalar::parse(item_type))
                else {
                    return Err(err(
                        line,
                        format!("unknown list types `{count_type} {item_type}`"),
                    ));
                };
                elements
                    .last_mut()
                    .ok_or_else(|| err(line, "property before any element".into()))?
                    .properties
                    .push(Property::List(property.to_string(), c, i));
            }
            ["property", kind, property] => {
                let scalar = Scalar::parse(kind)
                    .ok_or_else(|| err(line, format!("unknown property type `{kind}`")))?;
                elements
                    .last_mut()
                    .ok_or_else(|| err(line, "property before any element".into()))?
                    .properties
                    .push(Property::Scalar(property.to_string(), scalar));
            }
            ["comment", ..] | ["obj_info", ..] | [] => {}
            _ => return Err(err(line, format!("unexpected header line `{raw}`"))),
        }
    }
    let encoding = encoding.ok_or_else(|| err(2, "no `format` line".into()))?;
    Ok((encoding, elements, body_start))
}

/// Parses PLY bytes into a mesh; `name` is used in errors.
pub(crate) fn parse(bytes: &[u8], name: &str, scale: f64) -> Result<Mesh, MeshError> {
    let (encoding, elements, body_start) = header(bytes, name)?;
    let mut body = Body {
        bytes,
        pos: body_start,
        encoding,
        name,
    };
    let remaining = bytes.len().saturating_sub(body_start);
    let mut mesh = Mesh::default();
    for element in &elements {
        // Every record takes at least one byte (binary) or two (ASCII): counts beyond the
        // file's size are refused before allocating.
        if element.count > remaining {
            return Err(body.error(format!(
                "element `{}` claims {} records; the file has {remaining} bytes left",
                element.name, element.count
            )));
        }
        match element.name.as_str() {
            "vertex" => {
                let axis_of = |p: &str| ["x", "y", "z"].iter().position(|a| *a == p);
                if (0..3).any(|a| {
                    !element
                        .properties
                        .iter()
                        .any(|p| matches!(p, Property::Scalar(n, _) if axis_of(n) == Some(a)))
                }) {
                    return Err(body.error("vertex element lacks x, y or z".into()));
                }
                mesh.vertices.reserve(element.count);
                for _ in 0..element.count {
                    let mut p = [0.0; 3];
                    for property in &element.properties {
                        match property {
                            Property::Scalar(n, s) => {
                                let v = body.value(*s)?;
                                if let Some(a) = axis_of(n) {
                                    if !v.is_finite() {
                                        return Err(
                                            body.error("vertex coordinate is not finite".into())
                                        );
                                    }
                                    p[a] = v * scale;
                                }
                            }
                            Property::List(_, c, i) => {
                                let n = body.value(*c)? as usize;
                                for _ in 0..n {
                                    body.value(*i)?;
                                }
                            }
                        }
                    }
                    mesh.vertices.push(p);
                }
            }
            "face" => {
                for _ in 0..element.count {
                    for property in &element.properties {
                        match property {
                            Property::List(n, c, i)
                                if n == "vertex_indices" || n == "vertex_index" =>
                            {
                                let at = body.pos;
                                let count = body.value(*c)?;
                                if !(3.0..=1024.0).contains(&count) {
                                    return Err(MeshError::Binary {
                                        path: name.to_string(),
                                        offset: at,
                                        message: format!(
                                            "face with {count} corners (3 to 1024 accepted)"
                                        ),
                                    });
                                }
                                let mut fan = Fan::default();
                                for _ in 0..count as usize {
                                    let at = body.pos;
                                    let index = body.value(*i)?;
                                    if !(index >= 0.0
                                        && (index as usize) < mesh.vertices.len()
                                        && index.fract() == 0.0)
                                    {
                                        return Err(MeshError::Binary {
                                            path: name.to_string(),
                                            offset: at,
                                            message: format!("face index {index} does not name one of the {} vertices", mesh.vertices.len()),
                                        });
                                    }
                                    fan.push(index as u32, &mut mesh.triangles);
                                }
                            }
                            Property::List(_, c, i) => {
                                let n = body.value(*c)? as usize;
                                for _ in 0..n.min(remaining) {
                                    body.value(*i)?;
                                }
                            }
                            Property::Scalar(_, s) => {
                                body.value(*s)?;
                            }
                        }
                    }
                }
            }
            _ => {
                for _ in 0..element.count {
                    for property in &element.properties {
                        match property {
                            Property::Scalar(_, s) => {
                                body.value(*s)?;
                            }
                            Property::List(_, c, i) => {
                                let n = body.value(*c)? as usize;
                                for _ in 0..n.min(remaining) {
                                    body.value(*i)?;
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    if mesh.triangles.is_empty() {
        return Err(MeshError::Empty {
            path: name.to_string(),
        });
    }
    Ok(mesh)
}
