//! # `results.parquet`: the results rows as an Apache Parquet file
//!
//! Input: the [`Schema`] and the rows (run order). Output: the bytes of a Parquet file
//! (format 2, uncompressed, plain + dictionary encodings, one row group per 65 536 rows)
//! that pandas (`pyarrow`), polars and DuckDB read directly. Written with the `parquet`
//! crate's low-level column writer, without its Arrow layer and codecs (build time).
//!
//! Types: `index` REQUIRED INT64; every other column OPTIONAL (null = the empty CSV field):
//! int → INT64, float → DOUBLE, bool → BOOLEAN, text → BYTE_ARRAY annotated `String` (UTF-8).

use std::sync::Arc;

use parquet::basic::{Compression, ConvertedType, LogicalType, Repetition, Type as PhysicalType};
use parquet::column::writer::ColumnWriter;
use parquet::data_type::ByteArray;
use parquet::errors::ParquetError;
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;

use super::campaign::ValueKind;
use super::row::{Row, Schema, Value};

/// Rows per row group.
pub const ROW_GROUP_ROWS: usize = 65_536;

fn schema_type(schema: &Schema) -> Result<Type, ParquetError> {
    let mut fields = Vec::with_capacity(schema.columns.len());
    for (i, c) in schema.columns.iter().enumerate() {
        let rep = if i == 0 {
            Repetition::REQUIRED
        } else {
            Repetition::OPTIONAL
        };
        let t = match c.kind {
            ValueKind::Int => Type::primitive_type_builder(&c.name, PhysicalType::INT64),
            ValueKind::Float => Type::primitive_type_builder(&c.name, PhysicalType::DOUBLE),
            ValueKind::Bool => Type::primitive_type_builder(&c.name, PhysicalType::BOOLEAN),
            ValueKind::Text => Type::primitive_type_builder(&c.name, PhysicalType::BYTE_ARRAY)
                .with_logical_type(Some(LogicalType::String))
                .with_converted_type(ConvertedType::UTF8),
        }
        .with_repetition(rep)
        .build()?;
        fields.push(Arc::new(t));
    }
    Type::group_type_builder("results")
        .with_fields(fields)
        .build()
}

/// The Parquet file of `rows`.
pub fn to_bytes(schema: &Schema, rows: &[Row]) -> Result<Vec<u8>, ParquetError> {
    let props = WriterProperties::builder()
        .set_compression(Compression::UNCOMPRESSED)
        .set_created_by(format!(
            "slung-sitl mission sweep {} (parquet-rs)",
            env!("CARGO_PKG_VERSION")
        ))
        .build();
    let mut buf: Vec<u8> = Vec::new();
    {
        let mut w =
            SerializedFileWriter::new(&mut buf, Arc::new(schema_type(schema)?), Arc::new(props))?;
        for chunk in rows.chunks(ROW_GROUP_ROWS).chain(
            // An empty file still has its schema (and one empty row group).
            std::iter::once(&rows[..0]).filter(|_| rows.is_empty()),
        ) {
            let mut rg = w.next_row_group()?;
            let mut col = 0usize;
            while let Some(mut cw) = rg.next_column()? {
                let cells = chunk.iter().map(|r| &r.0[col]);
                let def: Vec<i16> = cells
                    .clone()
                    .map(|v| i16::from(!matches!(v, Value::Null)))
                    .collect();
                let def_levels = (col > 0).then_some(def.as_slice());
                match cw.untyped() {
                    ColumnWriter::Int64ColumnWriter(t) => {
                        let v: Vec<i64> = cells
                            .filter_map(|v| match v {
                                Value::Int(i) => Some(*i),
                                Value::Null => None,
                                other => other.as_f64().map(|x| x as i64),
                            })
                            .collect();
                        t.write_batch(&v, def_levels, None)?;
                    }
                    ColumnWriter::DoubleColumnWriter(t) => {
                        let v: Vec<f64> = cells.filter_map(Value::as_f64).collect();
                        t.write_batch(&v, def_levels, None)?;
                    }
                    ColumnWriter::BoolColumnWriter(t) => {
                        let v: Vec<bool> = cells
                            .filter_map(|v| match v {
                                Value::Bool(b) => Some(*b),
                                _ => None,
                            })
                            .collect();
                        t.write_batch(&v, def_levels, None)?;
                    }
                    ColumnWriter::ByteArrayColumnWriter(t) => {
                        let v: Vec<ByteArray> = cells
                            .filter(|v| !matches!(v, Value::Null))
                            .map(|v| ByteArray::from(v.as_text().into_bytes()))
                            .collect();
                        t.write_batch(&v, def_levels, None)?;
                    }
                    _ => {
                        return Err(ParquetError::General(format!(
                            "column {col}: unexpected column writer"
                        )))
                    }
                }
                cw.close()?;
                col += 1;
            }
            rg.close()?;
        }
        w.close()?;
    }
    Ok(buf)
}
