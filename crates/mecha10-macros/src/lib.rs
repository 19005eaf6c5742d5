//! `#[derive(Node)]`: gives a node type its name and exports its entry point.
//!
//! ```ignore
//! #[derive(Debug, Node)]
//! #[node(name = "my-custom-node")]
//! pub struct MyCustomNode { /* ... */ }
//! ```
//!
//! expands to an `impl mecha10_core::Node` with `NAME = "my-custom-node"`, and to an exported
//! function `__mecha10_node_entry_my_custom_node` returning the node's
//! `mecha10_core::NodeEntry`. The function has an unmangled symbol named after the node, so the
//! binaries that host nodes (`mecha10 dev`'s node host, the standalone robot binary) can call it
//! knowing only the node's name, wherever the type sits in its crate. Two nodes of one name in
//! one binary are a link error, as they should be.
#![warn(missing_docs)]

use proc_macro::TokenStream;
use quote::{format_ident, quote};
use syn::{parse_macro_input, DeriveInput, LitStr};

/// Derives `mecha10_core::Node`. Requires `#[node(name = "...")]`; the name is letters,
/// digits, `-` and `_`.
#[proc_macro_derive(Node, attributes(node))]
pub fn derive_node(input: TokenStream) -> TokenStream {
    let input = parse_macro_input!(input as DeriveInput);
    match expand(&input) {
        Ok(tokens) => tokens.into(),
        Err(e) => e.to_compile_error().into(),
    }
}

fn expand(input: &DeriveInput) -> syn::Result<proc_macro2::TokenStream> {
    let ident = &input.ident;
    let mut name: Option<LitStr> = None;
    for attr in input.attrs.iter().filter(|a| a.path().is_ident("node")) {
        attr.parse_nested_meta(|meta| {
            if meta.path.is_ident("name") {
                name = Some(meta.value()?.parse()?);
                Ok(())
            } else {
                Err(meta.error("unknown `node` attribute; expected `name = \"...\"`"))
            }
        })?;
    }
    let name = name.ok_or_else(|| {
        syn::Error::new_spanned(
            ident,
            "#[derive(Node)] needs a name: add #[node(name = \"my-node\")]",
        )
    })?;
    let text = name.value();
    if text.is_empty()
        || !text
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(syn::Error::new_spanned(
            &name,
            "a node name is letters, digits, `-` and `_`",
        ));
    }
    let (impl_generics, ty_generics, where_clause) = input.generics.split_for_impl();
    let node_impl = quote! {
        impl #impl_generics ::mecha10_core::Node for #ident #ty_generics #where_clause {
            const NAME: &'static str = #name;
        }
    };
    if !input.generics.params.is_empty() {
        // A generic node has no single entry point to export.
        return Ok(node_impl);
    }
    let entry = format_ident!("{}", entry_symbol(&text));
    Ok(quote! {
        #node_impl

        #[doc(hidden)]
        #[unsafe(no_mangle)]
        pub fn #entry() -> ::mecha10_core::NodeEntry {
            ::mecha10_core::NodeEntry::of::<#ident>()
        }
    })
}

/// The symbol under which a node's entry point is exported; hosts compute the same name.
fn entry_symbol(node_name: &str) -> String {
    format!("__mecha10_node_entry_{}", node_name.replace('-', "_"))
}
