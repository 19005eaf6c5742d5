//! `#[derive(Node)]`: gives a node type its name and registers its entry point.
//!
//! ```ignore
//! #[derive(Debug, Node)]
//! #[node(name = "my-custom-node")]
//! pub struct MyCustomNode { /* ... */ }
//! ```
//!
//! expands to an `impl mecha10_core::Node` with `NAME = "my-custom-node"`, and registers a
//! `mecha10_core::NodeRegistration` (the name, the type's module path and its
//! `mecha10_core::NodeEntry`) from a static constructor that runs before `main`. The
//! binaries that host nodes (`mecha10 dev`'s node host, the standalone robot binary) link the
//! node crates and list their nodes with `mecha10_core::registered_nodes`, wherever the types
//! sit in their crates; two nodes of one name there are an error that names both.
#![warn(missing_docs)]

use proc_macro::TokenStream;
use quote::{quote, quote_spanned};
use syn::{parse_macro_input, DeriveInput, LitStr};

/// Derives `mecha10_core::Node`. Requires `#[node(name = "...")]`; the name is letters,
/// digits, `-` and `_`. The type (a struct or an enum) must also implement
/// `mecha10_core::NodeImpl`.
///
/// Each mistake is a compile error at the offending tokens: a missing or repeated name, a
/// name with other characters (or with a scope, `@local/...`), an unknown key in
/// `#[node(...)]`, a union, a type without `impl NodeImpl`.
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
    if let syn::Data::Union(data) = &input.data {
        return Err(syn::Error::new_spanned(
            data.union_token,
            "#[derive(Node)] is for a struct or an enum, not a union",
        ));
    }
    let name = node_name(input)?;
    check_name(&name)?;
    let (impl_generics, ty_generics, where_clause) = input.generics.split_for_impl();
    let node_impl = quote! {
        impl #impl_generics ::mecha10_core::Node for #ident #ty_generics #where_clause {
            const NAME: &'static str = #name;
        }
    };
    if !input.generics.params.is_empty() {
        // A generic node has no single entry point to register.
        return Ok(node_impl);
    }
    // Spanned at the type's name: a type without `impl NodeImpl` fails here, and the error
    // (`NodeImpl`'s own message) points at the type, not at the `derive`.
    let entry = quote_spanned! {ident.span()=> ::mecha10_core::NodeEntry::of::<#ident> };
    Ok(quote! {
        #node_impl

        const _: () = {
            static REGISTRATION: ::mecha10_core::NodeRegistration =
                ::mecha10_core::NodeRegistration {
                    name: #name,
                    module_path: ::core::module_path!(),
                    entry: #entry,
                };

            extern "C" fn register() {
                ::mecha10_core::__private::register(&REGISTRATION);
            }

            // A static constructor: the loader calls `register` before `main`. `#[used]`
            // keeps it in the crate's object, and rustc links the `#[used]` statics of every
            // crate a binary links, so `extern crate` is all a host needs.
            // SAFETY (of the sections): each holds pointers to functions the loader calls once,
            // on one thread, before `main`, with the C ABI; `register` is such a function, and
            // it only takes a lock and pushes a `&'static` onto a `Vec`.
            #[used]
            #[cfg_attr(
                any(
                    target_os = "linux",
                    target_os = "android",
                    target_os = "freebsd",
                    target_os = "netbsd",
                    target_os = "openbsd",
                    target_os = "dragonfly",
                    target_os = "illumos",
                ),
                unsafe(link_section = ".init_array")
            )]
            #[cfg_attr(
                any(target_os = "macos", target_os = "ios"),
                unsafe(link_section = "__DATA,__mod_init_func")
            )]
            #[cfg_attr(windows, unsafe(link_section = ".CRT$XCU"))]
            static CONSTRUCTOR: extern "C" fn() = register;
        };
    })
}

/// The `name` of `#[node(name = "...")]`: given once, in one of the type's `node` attributes.
fn node_name(input: &DeriveInput) -> syn::Result<LitStr> {
    let mut name: Option<LitStr> = None;
    for attr in input.attrs.iter().filter(|a| a.path().is_ident("node")) {
        attr.parse_nested_meta(|meta| {
            if meta.path.is_ident("name") {
                let value: LitStr = meta.value()?.parse()?;
                if let Some(first) = &name {
                    return Err(syn::Error::new_spanned(
                        &value,
                        format!(
                            "a node has one name, and {:?} is given above",
                            first.value()
                        ),
                    ));
                }
                name = Some(value);
                Ok(())
            } else {
                let key = meta
                    .path
                    .get_ident()
                    .map_or_else(|| "this".to_string(), |i| format!("`{i}`"));
                Err(meta.error(format!(
                    "unknown `node` attribute {key}; the only one is `name = \"...\"`"
                )))
            }
        })?;
    }
    name.ok_or_else(|| {
        syn::Error::new_spanned(
            &input.ident,
            format!(
                "#[derive(Node)] needs a name: add #[node(name = \"{}\")]",
                kebab_case(&input.ident.to_string())
            ),
        )
    })
}

/// A node name is what `mecha10.json` can name: letters, digits, `-` and `_`.
fn check_name(name: &LitStr) -> syn::Result<()> {
    let text = name.value();
    if text.is_empty() {
        return Err(syn::Error::new_spanned(
            name,
            "a node name cannot be empty; it is letters, digits, `-` and `_`",
        ));
    }
    if let Some(bare) = text
        .strip_prefix("@local/")
        .or_else(|| text.strip_prefix("@mecha10/"))
    {
        return Err(syn::Error::new_spanned(
            name,
            format!("a node's name has no scope: write {bare:?}; `mecha10.json` adds `@local/`"),
        ));
    }
    match text
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '-' || *c == '_'))
    {
        Some(bad) => Err(syn::Error::new_spanned(
            name,
            format!("{text:?} is not a node name: {bad:?} is not allowed; a node name is letters, digits, `-` and `_`"),
        )),
        None => Ok(()),
    }
}

/// `MyCustomNode` → `my-custom-node`, for the example in an error.
fn kebab_case(ident: &str) -> String {
    let mut out = String::new();
    for (i, c) in ident.trim_start_matches("r#").chars().enumerate() {
        if c.is_ascii_uppercase() {
            if i > 0 {
                out.push('-');
            }
            out.push(c.to_ascii_lowercase());
        } else {
            out.push(if c == '_' { '-' } else { c });
        }
    }
    out
}
